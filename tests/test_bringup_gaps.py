"""ipb_bringup.gaps: missing samples counted from the stamps."""
import numpy as np
import pytest

from ipb_bringup.gaps import gap_text, sample_gaps


def test_no_gap_in_a_regular_stream():
    g = sample_gaps(np.arange(1000) * 1e-3)
    assert g["missing"] == 0 and g["gaps"] == 0 and g["period"] == pytest.approx(1e-3)
    assert gap_text("enc", np.arange(1000) * 1e-3) == ""


def test_dropped_samples_and_a_cut_are_counted():
    t = np.arange(3000) * 1e-3
    rng = np.random.default_rng(0)
    lost = rng.random(t.size) < 0.05
    lost[[0, -1]] = False
    lost[1000:3000 - 500] = False
    cut = (t >= 1.2) & (t < 1.4)  # 200 consecutive samples
    keep = ~(lost | cut)
    g = sample_gaps(t[keep][::-1])  # any order
    assert g["missing"] == int((~keep).sum()) and g["expected"] == t.size
    assert g["longest_s"] == pytest.approx(0.201, abs=1e-9) and g["longest_at"] == pytest.approx(1.199)
    text = gap_text("Encoders", t[keep], t0=0.0)
    assert text.startswith(f"Encoders: {(~keep).sum()} samples missing") and "longest 201 ms at t=1.20 s" in text


@pytest.mark.parametrize("t", [[], [0.0], [0.0, 1.0]])
def test_short_streams(t):
    assert sample_gaps(t)["missing"] == 0
