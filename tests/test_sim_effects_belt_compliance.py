"""Elastic belt: 6-state model, resonance sqrt(k / m_eff), rigid limit, passivity, API."""
import copy
import math

import numpy as np
import pytest

from ipb_sim.plant import Plant, PlantError
from ipb_msgs.rig import rig_from_dict
from ipb_sim.terms import TermError, term_class
from sim_effects_rigs import THESIS, force_rig, thesis

BELT = {"name": "belt_compliance", "stiffness": 2e4, "damping": 2.0}


def _two_mass_rig(stiffness):
    """Cart only, motor with negligible back-EMF damping: an undamped two-mass oscillator."""
    data = copy.deepcopy(THESIS)
    data.pop("pendulum")
    data["cart"]["viscous_friction"] = 0.0
    data["actuator"].update(torque_constant=1e-3, back_emf_constant=1e-3, resistance=1.0,
                            damping=0.0, inertia=2e-4, pulley_radius=0.01)  # M_motor 2 kg
    data["effects"] = [{"name": "belt_compliance", "stiffness": stiffness, "damping": 0.0}]
    return rig_from_dict(data)


@pytest.mark.parametrize("stiffness", [5e3, 4e4])
def test_resonance_is_sqrt_k_over_reduced_mass(stiffness):
    plant = Plant(_two_mass_rig(stiffness), compiled=False)
    A, B = plant.linearize([0, 0, 0, 0, 0, 0], 0.0)
    assert A.shape == (6, 6) and B.shape == (6, 1)
    m_cart, m_motor = plant.core[0], plant.core[8]
    assert m_motor == pytest.approx(2.0)
    m_eff = m_cart * m_motor / (m_cart + m_motor)
    omega = np.max(np.abs(np.linalg.eigvals(A).imag))
    assert omega == pytest.approx(math.sqrt(stiffness / m_eff), rel=1e-4)


def test_simulated_ringing_has_the_resonance_period():
    stiffness = 5e3
    plant = Plant(_two_mass_rig(stiffness), compiled=False, max_step=0.0002)
    t = np.arange(0.0, 0.5, 0.0002)
    s = plant.simulate([0, 0, 0, 0, 0.001, 0], t, 0.0)  # belt pre-stretched by 1 mm
    stretch = s[:, 4] - s[:, 0]
    crossings = t[1:][np.diff(np.sign(stretch)) > 0]
    m_eff = plant.core[0] * plant.core[8] / (plant.core[0] + plant.core[8])
    assert np.mean(np.diff(crossings)) == pytest.approx(2 * math.pi * math.sqrt(m_eff / stiffness),
                                                        rel=1e-3)


def test_stiff_belt_approaches_the_rigid_drive():
    t = np.arange(0.0, 2.0, 0.002)
    u = np.where(t > 0.1, 4.0, -2.0)
    belt = Plant(thesis([{"name": "belt_compliance", "stiffness": 2e5, "damping": 50.0}]),
                 compiled=False)
    rigid = Plant(thesis(), compiled=False)
    # Positions agree; speeds carry the (physical) belt ringing of a few mm/s at ~80 Hz.
    np.testing.assert_allclose(belt.simulate([0, 0.2, 0, 0], t, u)[:, :2],
                               rigid.simulate([0, 0.2, 0, 0], t, u)[:, :2], atol=2e-5)


def test_belt_never_adds_energy_when_unpowered():
    plant = Plant(thesis([BELT]), compiled=False, max_step=0.0005)
    t = np.linspace(0.0, 2.0, 4001)
    s = plant.simulate([0, 0.5, 0.05, 0, 0.002, 0.0], t, 0.0)
    energy = plant.energy(s)
    assert np.all(np.diff(energy) <= 1e-12 * np.max(np.abs(energy)))
    assert energy[0] - energy[-1] > 0.5 * 0.5 * BELT["stiffness"] * 0.002 ** 2  # spring energy gone


def test_state_length_in_equals_state_length_out():
    plant = Plant(thesis([BELT]), compiled=False)
    t = np.arange(0.0, 0.1, 0.002)
    assert plant.n_states == 6 and plant.state_names[4:] == ("x_motor", "x_motor_dot")
    assert plant.simulate([0, 0, 0, 0], t, 1.0).shape == (t.size, 4)
    full = plant.simulate([0, 0, 0, 0, 0, 0], t, 1.0)
    assert full.shape == (t.size, 6)
    assert plant.step([0, 0, 0, 0], 1.0, 0.01).shape == (4,)
    np.testing.assert_allclose(plant.step(full[0], 1.0, t[1]), full[1], atol=1e-15)
    assert plant.derivatives([0, 0, 0, 0], 1.0).shape == (4,)


def test_rigid_rigs_keep_the_four_state_model():
    plant = Plant(thesis(), compiled=False)
    assert plant.n_states == 4 and plant.core.size == 9 and plant.core[8] == 0.0
    A, B = plant.linearize()
    assert A.shape == (4, 4)
    with pytest.raises(PlantError):
        plant.simulate([0, 0, 0, 0, 0, 0], np.arange(3.0), 0.0)


def test_belt_needs_a_motor_with_inertia():
    with pytest.raises(PlantError, match="belt_compliance"):
        Plant(force_rig([BELT]), compiled=False)


@pytest.mark.parametrize("params", [{"stiffness": 0.0, "damping": 1.0},
                                    {"stiffness": 1e4, "damping": -1.0}])
def test_bad_belt_parameters_are_rejected(params):
    with pytest.raises(TermError):
        term_class("belt_compliance")(**params)
