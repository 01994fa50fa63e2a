"""The compare HTML report: seconds from the start (the start once), absent values as a dash."""
import numpy as np

from ipb_vision.compare import compare
from ipb_vision.report import write_report

EPOCH = 1700000005.12


def test_epoch_stamps_and_a_still_cart(tmp_path):
    t_e = EPOCH + np.arange(0, 6, 0.002)
    pos_e = np.stack([np.zeros_like(t_e), np.pi + 0.5 * np.sin(2 * np.pi * 0.8 * (t_e - EPOCH))], axis=1)
    t_v = EPOCH + np.arange(0.01, 5.9, 1 / 30)
    pos_v = np.stack([np.zeros_like(t_v), np.interp(t_v - 0.04, t_e, pos_e[:, 1])], axis=1)
    summary, series = compare(t_e, pos_e, t_v, pos_v)
    assert np.isnan(summary["lag_s"]["cart_xcorr"])     # the cart never moved: no cart lag
    page = write_report(summary, series, tmp_path / "rep", "synthetic").read_text()
    text = page.split("<img")[0]
    assert "Recording starts at stamp 1700000005.120 s (2023-11-14 22:13:25.120 UTC)" in text
    assert text.count("1700000005") == 1 and "nan" not in text.lower()
    assert "from the cart: \u2014;" in text
