<?xml version="1.0" encoding="UTF-8" ?>
<!-- trb-publish's own Fast DDS profile (trb_ros.ros.publish.use_fast_acks): its writers send
     a heartbeat every 50 ms while a sample is unacknowledged, not every 3 s (Fast DDS's
     default), since a reliable reader acknowledges on a heartbeat and trb-publish waits for
     that acknowledgement before it ends.  Only trb-publish's process reads it, and only when
     the user names no profiles file of their own. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="trb_publish_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
