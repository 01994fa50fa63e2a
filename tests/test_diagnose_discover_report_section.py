"""The term search's HTML section (ipb_sim.diagnose.discover.report_section): the held-out coefficient cell."""
import pytest

from ipb_sim.diagnose.discover import report_section
from ipb_sim.diagnose.discover.constancy import Constancy


@pytest.mark.parametrize("c,text", [
    (None, "-"),
    (Constancy(-0.02, 1e-5, -0.02002, 2e-5).to_json(), "-0.02002 (+0 %, z -0.9)"),
    (Constancy(1.115e-3, 4.9e-6, 8.137e-4, 2.4e-5).to_json(), "0.0008137 (-27 %, z -12.3): not constant"),
    (Constancy(1.0, 0.0, 1.1, 0.0).to_json(), "1.1 (+10 %, z inf): not constant"),
    (Constancy(1.0, 1e-3, float("nan"), 1e-3).to_json(), "refit failed: not constant"),
])
def test_held_out_cell(c, text):
    assert report_section._held(c) == text
