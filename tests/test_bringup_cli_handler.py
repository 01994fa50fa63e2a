"""The one bad-input handler of ``ipb`` (ipb_bringup.cli): one line, exit 2; Ctrl-C 130; warnings held."""
import os
import types
import warnings

import pytest

from ipb_bringup import cli
from ipb_msgs.errors import IpbError


def _tool(body):
    return types.SimpleNamespace(main=body)


@pytest.mark.parametrize("argv, line", [
    (["bag"], "ipb bag: error: the following arguments are required: action"),
    (["rig", "frobnicate"], "ipb rig: error: argument action: invalid choice: 'frobnicate'"),
    (["kpi"], "ipb kpi: error: the following arguments are required: bag"),
    (["bag", "recover", "only-one"], "ipb bag recover: error: the following arguments are required: fixed"),
])
def test_argument_errors_are_one_line_without_usage(capsys, argv, line):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(line) and err.count("\n") == 1 and "usage:" not in err


def test_ctrl_c_says_interrupted_and_exits_130(capsys):
    def body(args):
        raise KeyboardInterrupt
    assert cli.run_tool("ipb demo", _tool(body), types.SimpleNamespace()) == 130
    assert capsys.readouterr().err == "ipb demo: interrupted\n"


def test_other_warnings_are_dropped_when_the_tool_fails(capsys):
    def body(args):
        warnings.warn("overflow encountered in square", RuntimeWarning)
        raise IpbError("the recording is unusable")
    assert cli.run_tool("ipb demo", _tool(body), types.SimpleNamespace()) == 2
    assert capsys.readouterr().err == "ipb demo: error: the recording is unusable\n"


def test_other_warnings_are_shown_after_a_tool_that_succeeds(capsys, monkeypatch):
    shown = []
    monkeypatch.setattr(warnings, "showwarning", lambda message, category, *rest, **kw: shown.append(
        (str(message), category)))

    def body(args):
        warnings.warn("precision lost", RuntimeWarning)
        print("result")
        assert not shown  # held until the tool has succeeded
        return 0
    assert cli.run_tool("ipb demo", _tool(body), types.SimpleNamespace()) == 0
    assert capsys.readouterr().out == "result\n" and shown == [("precision lost", RuntimeWarning)]


def test_native_logging_is_silenced(monkeypatch):
    cv2 = pytest.importorskip("cv2")
    for name in cli.NATIVE_LOG_QUIET:
        monkeypatch.delenv(name, raising=False)
    before = cv2.utils.logging.getLogLevel()
    try:
        cli.quiet_native_logs()
        assert {k: os.environ[k] for k in cli.NATIVE_LOG_QUIET} == cli.NATIVE_LOG_QUIET
        assert cv2.utils.logging.getLogLevel() == cv2.utils.logging.LOG_LEVEL_SILENT
    finally:
        cv2.utils.logging.setLogLevel(before)


def test_ctrl_c_while_the_tool_is_imported_is_the_same_line(capsys, monkeypatch):
    def interrupted(name):
        raise KeyboardInterrupt
    monkeypatch.setattr(cli.importlib, "import_module", interrupted)
    assert cli.main(["kpi", "x.mcap"]) == 130
    assert capsys.readouterr().err == "ipb kpi: interrupted\n"


def test_an_error_raised_on_top_of_ctrl_c_is_an_interrupt_and_others_propagate(capsys):
    def compiled(args):  # what numba does: the interrupt is set, SystemError raised over it
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise SystemError("returned a result with an exception set")  # noqa: B904
    assert cli.run_tool("ipb demo", _tool(compiled), types.SimpleNamespace()) == 130
    assert capsys.readouterr().err == "ipb demo: interrupted\n"

    def bug(args):
        raise SystemError("a real bug")
    with pytest.raises(SystemError, match="a real bug"):
        cli.run_tool("ipb demo", _tool(bug), types.SimpleNamespace())
