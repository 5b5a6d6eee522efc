"""trb_ros: live train-rail-bridge CS/FDS spectra for ROS 2 Jazzy."""
__version__ = '0.1.0'
