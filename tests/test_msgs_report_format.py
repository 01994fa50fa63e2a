"""Times and absent values in the HTML reports (ipb_msgs.report_format)."""
import pytest

from ipb_msgs.report_format import ABSENT, fmt_start, fmt_value


@pytest.mark.parametrize("value, text", [(None, ABSENT), (float("nan"), ABSENT), (float("inf"), ABSENT),
                                         ("x", ABSENT), (1.23456789, "1.23457"), (0, "0")])
def test_fmt_value(value, text):
    assert fmt_value(value) == text


def test_fmt_value_with_unit():
    assert fmt_value(2.5, ".2f", "ms") == "2.50 ms" and fmt_value(None, ".2f", "ms") == ABSENT


@pytest.mark.parametrize("t0, text", [(0.002, "0.002 s"),
                                      (1700000005.12, "1700000005.120 s (2023-11-14 22:13:25.120 UTC)")])
def test_fmt_start(t0, text):
    assert fmt_start(t0) == text
