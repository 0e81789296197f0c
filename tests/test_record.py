"""``mirrorbot record``'s choice of the graph's topics (``--all``, ``--regex``, ``--exclude``)
without DDS, and its one-line refusals."""
import pytest

from mirrorbot_ros import record_node


def test_graph_filter_chooses_as_ros2_bag_record_does():
    assert record_node.graph_filter() is None           # the listed topics only
    everything = record_node.graph_filter(all_topics=True)
    assert everything("/s2/pose") and everything("/rosout")
    assert not everything("/s2/_hidden/x") and not everything("/_private")
    some = record_node.graph_filter(regex="/s[0-9]+/.*", exclude=".*/activations/.*")
    assert some("/s2/pose") and some("/s10/cmd_vel")
    assert not some("/teacher/pose")                   # the whole name must match
    assert not some("/s2/activations/hidden")          # excluded
    assert not some("/x/s2/pose")
    # --all takes precedence over --regex, as in rosbag2
    assert record_node.graph_filter(all_topics=True, regex="/s2/.*")("/teacher/pose")


@pytest.mark.parametrize("argv, why", [
    (["--regex", "("], "--regex/--exclude is not a regular expression"),
    (["--all", "--exclude", "[a-"], "--regex/--exclude is not a regular expression"),
    (["--exclude", "/s6/.*"], "--exclude goes with --all or --regex"),
    (["--all", "--topics", "teacher/pose"], "topic names must be absolute"),
])
def test_bad_choices_are_refused_in_one_line(argv, why, tmp_path, capsys):
    assert record_node.main(["--out", str(tmp_path / "bag")] + argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and why in err[0], err
    assert not (tmp_path / "bag").exists() and not (tmp_path / "bag.partial").exists()
