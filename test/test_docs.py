"""README tells what the code declares: the parameter tables and the topic contract."""
from pathlib import Path
import re

from trb_ros.interface import TOPICS
from trb_ros.tools.spectra_cli import parameter_tables

README = (Path(__file__).parents[1] / 'README.md').read_text()


def test_readme_parameter_tables_are_the_declarations():
    # README's tables are the output of `trb-spectra --list-parameters --markdown`
    m = re.search(r'<!-- begin parameters.*?-->\n(.*?)\n<!-- end parameters -->', README, re.S)
    assert m, 'README has no generated parameter tables'
    assert m.group(1).strip() == parameter_tables(markdown=True).strip(), (
        'README and the declarations disagree: paste `trb-spectra --list-parameters '
        '--markdown` between the markers')


def test_readme_topic_table_names_every_topic_with_its_type():
    m = re.search(r'<!-- begin topics.*?-->\n(.*?)\n<!-- end topics -->', README, re.S)
    assert m, 'README has no topic table'
    rows = [r for r in m.group(1).splitlines() if r.startswith('| ') and '`' in r]
    found = {}
    for r in rows:
        cells = [c.strip() for c in r.strip('|').split('|')]
        found[cells[1].strip('`')] = cells[2].strip('`')
    assert found == {k: t.type_name for k, t in TOPICS.items()}
