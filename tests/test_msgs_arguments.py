"""ipb_msgs.arguments.number: finite, ranged argparse types with one-line messages."""
import argparse

import pytest

from ipb_msgs.arguments import MAX_DOMAIN_ID, domain_id, number


@pytest.mark.parametrize("kind, text, value", [
    (number(0, 1000, low_open=True), "60", 60.0),
    (number(0, 1000, low_open=True), "1000", 1000.0),
    (number(0), "0", 0.0),
    (number(0, integer=True), "7", 7),
    (number(-180, 180), "-180", -180.0),
    (domain_id, str(MAX_DOMAIN_ID), MAX_DOMAIN_ID),
])
def test_values_in_range_are_parsed(kind, text, value):
    assert kind(text) == value and type(kind(text)) is type(value)


@pytest.mark.parametrize("kind, text, message", [
    (number(0, 1000, low_open=True), "0", "must be positive and <= 1000, got 0"),
    (number(0, 1000, low_open=True), "inf", "'inf' is not a finite number"),
    (number(0, 1000, low_open=True), "nan", "'nan' is not a finite number"),
    (number(0, 1000, low_open=True), "1e12", "must be positive and <= 1000, got 1e12"),
    (number(0, low_open=True), "-1", "must be positive, got -1"),
    (number(0), "-1", "must be >= 0, got -1"),
    (number(high=5, high_open=True), "5", "must be < 5, got 5"),
    (number(0, integer=True), "-1", "must be >= 0, got -1"),
    (number(0, integer=True), "1e9", "'1e9' is not an integer"),
    (number(0), "abc", "'abc' is not a number"),
    (domain_id, "-1", f"must be >= 0 and <= {MAX_DOMAIN_ID}, got -1"),
    (domain_id, "999", f"must be >= 0 and <= {MAX_DOMAIN_ID}, got 999"),
])
def test_bad_values_raise_one_line(kind, text, message):
    with pytest.raises(argparse.ArgumentTypeError) as err:
        kind(text)
    assert str(err.value) == message


def test_argparse_puts_the_option_name_before_the_message():
    parser = argparse.ArgumentParser(exit_on_error=False)
    parser.add_argument("--fps", type=number(0, 1000, low_open=True))
    with pytest.raises(argparse.ArgumentError, match="argument --fps: must be positive and <= 1000, got 1e12"):
        parser.parse_args(["--fps", "1e12"])
