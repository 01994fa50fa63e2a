"""ipb_msgs.commanders: a second publisher on the command topic is a conflict, named."""
from types import SimpleNamespace

from ipb_msgs.commanders import CommanderGuard, describe, endpoint_names


def test_endpoint_names_join_namespace_and_node():
    eps = [SimpleNamespace(node_name="controller", node_namespace="/"),
           SimpleNamespace(node_name="controller", node_namespace="/bench2/")]
    assert endpoint_names(eps) == ["/bench2/controller", "/controller"]


def test_describe_counts_repeated_names():
    assert describe(["/controller", "/controller", "/student"]) == "/controller x2, /student"


def test_guard_reports_start_change_and_end_of_a_conflict():
    guard = CommanderGuard("/ipb/motor/voltage")
    assert guard.update(["/controller"]) is None and not guard.conflict
    text = guard.update(["/controller", "/controller"])
    assert guard.conflict and text == ("2 publishers on /ipb/motor/voltage (/controller x2): "
                                       "braking until only one commander is left")
    assert guard.update(["/controller", "/controller"]) is None  # unchanged: no repeat
    assert "3 publishers" in guard.update(["/controller", "/controller", "/play"])
    assert guard.message() == "3 commanders on /ipb/motor/voltage: /controller x2, /play"
    assert guard.update(["/controller"]).startswith("one commander again")
    assert not guard.conflict and guard.message() == "" and guard.conflicts == 1


def test_no_publisher_is_no_conflict():
    guard = CommanderGuard()
    assert guard.update([]) is None and not guard.conflict
