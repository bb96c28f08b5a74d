"""The embedded solver says when its step does not resolve the dynamics (fixed sub-steps:
fcs_resolution.c; adaptive RK4: its error estimate's stiffness detection, fcs_stiffness.c), and
advisory conditions do not stop strict importers.

References are independent of the runtime: the stability functions R(z) = 1 + z b^T (I - zA)^-1 1
computed here from the Butcher tableaux of RK4 and 3-stage Radau IIA, RK4's published stability
limits on the axes (2.785 on the negative real axis, 2 sqrt 2 on the imaginary one), the
closed-form stiffness of the variable stiffness joint and the frequency of a spring between two
inertias."""

from __future__ import annotations

import math
import re

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq

from cosim.core.fmu_unit import FmuUnit
from fmi_helpers import FMI_VERSIONS, Instance
from fmu_src.export.build import build_fmu
from fmu_src.model.lagrange import PlantBuilder
from fmu_src.plants.variable_stiffness_joint import stiffness

DT = 0.002          # s, communication step
TOL = 1e-3          # the runtime's amplification-error limit per sub-step (FCS_RESOLUTION_TOL)
S6 = math.sqrt(6.0)
TABLEAUX = {
    "rk4": (np.array([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1, 0]]),
            np.array([1, 2, 2, 1]) / 6),
    "radau_iia": (np.array([[(88 - 7 * S6) / 360, (296 - 169 * S6) / 1800, (-2 + 3 * S6) / 225],
                            [(296 + 169 * S6) / 1800, (88 + 7 * S6) / 360, (-2 - 3 * S6) / 225],
                            [(16 - S6) / 36, (16 + S6) / 36, 1 / 9]]),
                  np.array([(16 - S6) / 36, (16 + S6) / 36, 1 / 9])),
}
STIFF = re.compile(r"solver\.method = 0 \(rk4\): the error estimate holds the step at RK4's "
                   r"stability limit at t = (\S+) s: steps of (\S+) s \(solver\.step = (\S+) s\) "
                   r"have h\*\|lambda\| = (\S+), \|lambda\| = (\S+) 1/s \(states ([\w, ]+)\)")
RK4_REAL_LIMIT = 2.785   # RK4's stability limit on the negative real axis (Hairer & Wanner I)
ADVISORY = re.compile(r"solver\.method = \d \((\w+)\): the sub-step (\S+) s .* eigenvalue (.+?) "
                      r"1/s \(states ([\w, ]+)\), has h\*\|lambda\| = (\S+) .*solver\.step <= "
                      r"(\S+) s would resolve it")


def amplification(method: str, z: complex) -> complex:
    A, b = TABLEAUX[method]
    return 1 + z * b @ np.linalg.solve(np.eye(len(b)) - z * A, np.ones(len(b)))


def accuracy_limit(method: str, direction: complex) -> float:
    """The |z| along ``direction`` where the per-step amplification error reaches TOL."""
    return brentq(lambda r: abs(amplification(method, r * direction) - np.exp(r * direction))
                  - TOL, 1e-3, 10.0)


def oscillator(omega: float, method: str, step: float):
    """q'' = -omega^2 q + u: eigenvalues +/- i omega."""
    b = PlantBuilder("oscillator", "undamped oscillator")
    k = b.parameter("k", omega**2, "N/m", "stiffness of a unit mass", positive=True)
    q = b.coordinate("q", "m", "position")
    u = b.input("u", "N", "force")
    b.T = 0.5 * q.vel**2
    b.V = 0.5 * k * q.pos**2
    b.Q = ca.vertcat(u)
    b.output("q", q.pos, "m", "position")
    b.solver = {"method": method, "step": step}
    return b.derive(initial_state={"q": 1e-3})


def decay(rate: float, method: str, step: float):
    """z' = -rate z + u beside a free coordinate: the dominant eigenvalue is -rate."""
    b = PlantBuilder("decay", "first-order decay")
    a = b.parameter("a", rate, "1/s", "decay rate", positive=True)
    q = b.coordinate("q", "m", "free coordinate")
    z = b.first_order_state("z", "", "decaying state")
    u = b.input("u", "", "added to z'")
    b.T = 0.5 * q.vel**2
    b.rate(z, -a * z + u)
    b.output("z", z, "", "z")
    b.solver = {"method": method, "step": step}
    return b.derive(initial_state={"z": 1.0})


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """(plant, method) -> FMU with sub-step DT / 8 (parameters set the dynamics per test)."""
    d = tmp_path_factory.mktemp("resolution")
    out = {}
    for make in (oscillator, decay):
        for method in TABLEAUX:
            out[make.__name__, method] = build_fmu(make(1.0, method, DT / 8),
                                                   d / f"{make.__name__}_{method}.fmu")
    return out


def advisories(fmu, parameters: dict, steps: int = 50, strict: bool = False):
    unit = FmuUnit("plant", fmu, {**parameters, "strict": float(strict)})
    unit.reset(0.0, DT)
    for k in range(steps):
        unit.advance(k * DT, DT, np.zeros(1))
    unit.close()
    return unit.advisories, list(unit.log)


H = DT / 8   # the sub-step of the test FMUs


@pytest.mark.parametrize("method", list(TABLEAUX))
def test_an_oscillation_is_reported_just_beyond_the_accuracy_limit_of_the_method(fmus, method):
    limit = accuracy_limit(method, 1j)   # h omega where the error per sub-step reaches 1e-3
    below, _ = advisories(fmus["oscillator", method], {"k": (0.98 * limit / H) ** 2})
    above, _ = advisories(fmus["oscillator", method], {"k": (1.02 * limit / H) ** 2})
    assert below == []
    assert len(above) == 1, above                  # once for the whole excursion
    m = ADVISORY.search(above[0])
    assert m and m[1] == method and float(m[2]) == pytest.approx(H) and m[4] == "q"
    assert float(m[5]) == pytest.approx(1.02 * limit, rel=1e-3)
    needed = float(m[6])                            # rounded down to two digits
    assert 0.9 * limit / (1.02 * limit / H) <= needed <= limit / (1.02 * limit / H)


def test_rk4_reports_leaving_its_stability_region_at_the_published_limits(fmus):
    """RK4 is stable for h lambda in [-2.785, 0] on the real axis and for |h omega| <= 2 sqrt 2
    on the imaginary axis (Hairer & Wanner I, IV.2)."""
    grows = "outside the method's stability region: the mode grows"
    for make, param, limit in (("decay", "a", 2.785), ("oscillator", "k", 2 * math.sqrt(2))):
        for hl, unstable in ((0.99 * limit, False), (1.01 * limit, True)):
            value = hl / H if make == "decay" else (hl / H) ** 2
            found, _ = advisories(fmus[make, "rk4"], {param: value}, steps=5)
            assert len(found) == 1 and (grows in found[0]) == unstable, (make, hl, found)
            assert f"states {'z' if make == 'decay' else 'q'}" in found[0]


def test_radau_accepts_a_stiff_decay_far_beyond_its_step_and_reports_a_fast_oscillation(fmus):
    """L-stable Radau IIA damps what the exact flow damps within the sub-step (h a = 700: the
    electrical pole of the flexible link), but also an undamped oscillation it cannot follow."""
    stiff, _ = advisories(fmus["decay", "radau_iia"], {"a": 700.0 / H})
    assert stiff == []
    fast, _ = advisories(fmus["oscillator", "radau_iia"], {"k": (3.0 / H) ** 2})
    assert len(fast) == 1 and "radau_iia" in fast[0] and "states q" in fast[0]


@pytest.mark.parametrize("version", FMI_VERSIONS)
def test_advisories_return_ok_unless_strict(fmus, tmp_path, version):
    """A strict importer (fmusim, OMSimulator) stops at the first call that does not return OK:
    with the default strict = 0 every call of a run with an advisory returns OK, and the
    advisory is in the log with category logStatusWarning; strict = 1 returns a warning."""
    fmu = build_fmu(oscillator(1.0, "rk4", DT / 8), tmp_path / f"osc{version}.fmu",
                    fmi_version=version)
    for strict in (0.0, 1.0):
        inst = Instance(fmu)
        calls = []
        inst.fmu.fmiCallLogger = calls.append
        inst.initialize({"k": (3.0 / H) ** 2, "strict": strict})
        for k in range(5):
            inst.step(k * DT, DT)
        statuses = [c.rsplit(" -> ", 1)[1] for c in calls if " -> " in c and "DoStep" in c]
        assert len(statuses) == 5
        assert statuses == (["OK"] * 5 if not strict else ["WARNING"] + ["OK"] * 4), calls
        assert sum("does not resolve the dynamics" in m for _, m in inst.log) == 1
        assert all(s == strict for s, m in inst.log), inst.log   # status 0 or 1
        inst.free()


# --- the case of the reliability issue: the variable stiffness joint near theta_s = Omega / n --

TARGET = 2.49986           # rad: K = 1.43e9 N.m/rad, pivot 0.8 um from the chute's end
H_VSJ, J_P = 0.09, 0.105   # kg.m2, Table 1


def drive_theta_s_to_the_end_of_the_chute(fmu, step: float, settings: dict | None = None):
    """theta_s pulled to TARGET by tau_s = 2 (TARGET - theta_s) - 0.05 theta_s' for 2 s,
    tau_p a 1 N.m square wave of period 0.2 s; returns (K per step, advisories)."""
    unit = FmuUnit("plant", fmu, {"solver.step": step, **(settings or {})})
    unit.reset(0.0, DT)
    names = list(unit.outputs)
    iK, its, itsd = names.index("K"), names.index("theta_s"), names.index("theta_s_dot")
    K = []
    for k in range(1000):
        y = unit.output(0.0, None)
        K.append(y[iK])
        tau_s = 2.0 * (TARGET - y[its]) - 0.05 * y[itsd]
        unit.advance(k * DT, DT, np.array([1.0 if (k // 50) % 2 == 0 else -1.0, tau_s, 0, 0, 0]))
    K.append(unit.output(0.0, None)[iK])
    unit.close()
    return np.array(K), unit.advisories


def test_the_vsj_near_the_end_of_its_chute_is_reported_at_steps_that_get_it_wrong(plant_fmus):
    fmu = plant_fmus("variable_stiffness_joint")
    K_ref = stiffness(TARGET, 1e4, 0.015, 0.006)
    assert K_ref == pytest.approx(1.4348e9, rel=1e-4)
    K, quiet = drive_theta_s_to_the_end_of_the_chute(fmu, 1e-6)
    assert quiet == []
    assert K[-1] == pytest.approx(K_ref, rel=1e-2)   # the pivot reached the target (to 4e-7 rad)
    for step in (2.5e-4, 1e-5):
        K_step, found = drive_theta_s_to_the_end_of_the_chute(fmu, step)
        assert found, step
        for text in found:
            m = ADVISORY.search(text)
            assert m and m[1] == "rk4" and m[4] == "q, theta_p", text
            assert float(m[6]) < step
            # the estimate is the spring's frequency between the two inertias at that time
            t = float(re.search(r"at t = (\S+) s", text)[1])
            omega = math.sqrt(K_step[round(t / DT)] * (1 / H_VSJ + 1 / J_P))
            im = float(m[3].split("+/-")[1].rstrip("i"))
            assert im == pytest.approx(omega, rel=0.02), (text, omega)
    assert K_step[-1] == pytest.approx(K_ref, rel=1e-2)     # 1e-5 s: reported, yet right here
    K_coarse, _ = drive_theta_s_to_the_end_of_the_chute(fmu, 2.5e-4)
    assert K_coarse[-1] < 0.01 * K_ref                      # 2.5e-4 s: reported, and wrong


def test_adaptive_rk4_reports_a_stiff_decay_at_its_stability_limit(fmus):
    """z' = -a z with adaptive steps (tolerance 1e-6, at most H): at a = 1e5 the error estimate
    holds RK4 near its real-axis limit h a = 2.785, and says so once, with |lambda| = a; at
    a = 100 the steps are set by accuracy (silent); Radau IIA is not limited (silent)."""
    adaptive = {"solver.tolerance": 1e-6}
    found, _ = advisories(fmus["decay", "rk4"], {**adaptive, "a": 1e5}, steps=20)
    assert len(found) == 1, found
    m = STIFF.search(found[0])
    assert m and m[6] == "z" and float(m[3]) == pytest.approx(H), found
    assert float(m[5]) == pytest.approx(1e5, rel=0.02)
    assert 0.9 * RK4_REAL_LIMIT <= float(m[4]) <= 1.05 * RK4_REAL_LIMIT
    assert advisories(fmus["decay", "rk4"], {**adaptive, "a": 100.0}, steps=20)[0] == []
    assert advisories(fmus["decay", "radau_iia"], {**adaptive, "a": 1e5}, steps=20)[0] == []


def test_the_vsj_near_the_end_of_its_chute_with_adaptive_rk4_is_right_and_reported_stiff(
        plant_fmus):
    """The case above with adaptive steps (tolerance 1e-6, at most 2.5e-4 s): the error
    estimate keeps K(2 s) right and reports that it holds RK4 at its stability limit, with
    |lambda| the spring's frequency between the two inertias at that time (to 2 %); Radau IIA
    with the same settings is right and silent."""
    fmu = plant_fmus("variable_stiffness_joint")
    K_ref = stiffness(TARGET, 1e4, 0.015, 0.006)
    adaptive = {"solver.tolerance": 1e-6}
    K, found = drive_theta_s_to_the_end_of_the_chute(fmu, 2.5e-4, adaptive)
    assert K[-1] == pytest.approx(K_ref, rel=1e-2)
    assert found
    for text in found:
        m = STIFF.search(text)
        assert m and set(m[6].split(", ")) == {"q", "theta_p"}, text
        omega = math.sqrt(K[round(float(m[1]) / DT)] * (1 / H_VSJ + 1 / J_P))
        assert float(m[5]) == pytest.approx(omega, rel=0.02), (text, omega)
    K, quiet = drive_theta_s_to_the_end_of_the_chute(fmu, 2.5e-4, {**adaptive,
                                                                    "solver.method": 1})
    assert quiet == [] and K[-1] == pytest.approx(K_ref, rel=1e-2)


@pytest.mark.parametrize("version", FMI_VERSIONS)
def test_the_flexible_links_range_warning_no_longer_stops_a_strict_importer(plant_fmus,
                                                                            version):
    """A 60 V pulse bends the link past the small-deflection range |w(l)| <= 0.07 m, the
    advisory that made fmusim and OMSimulator abort: every doStep now returns OK, the advisory
    is logged (category logStatusWarning); strict = 1 restores fmi2Warning/fmi3Warning."""
    for strict in (0.0, 1.0):
        inst = Instance(plant_fmus("flexible_link", version))
        calls = []
        inst.fmu.fmiCallLogger = calls.append
        inst.initialize({"strict": strict})
        for k in range(200):
            inst.set({"V": 60.0 if k < 100 else -60.0})
            inst.step(k * DT, DT)
        statuses = [c.rsplit(" -> ", 1)[1] for c in calls if "DoStep" in c]
        warned = [m for _, m in inst.log if m.startswith("tip_deflection = ")]
        assert len(statuses) == 200 and warned, inst.log
        assert statuses.count("WARNING") == (len(warned) if strict else 0)
        assert set(statuses) <= {"OK", "WARNING"}
        inst.free()


def test_the_radius_below_which_the_runtime_skips_the_test_is_inside_the_accuracy_region():
    """fcs_solver.c accepts |h lambda| <= resolved_radius without evaluating R: the largest
    amplification error on that circle (hence on the disc, R - exp being analytic there) must
    be within the limit."""
    from fmu_src.export.build import RUNTIME_DIR
    source = (RUNTIME_DIR / "fcs_solver.c").read_text()
    radii = dict(re.findall(r'\{"(\w+)", FCS_SOLVER_\w+, \w+_amplification, ([\d.]+)\}', source))
    assert set(radii) == set(TABLEAUX)
    for method, radius in radii.items():
        circle = float(radius) * np.exp(1j * np.linspace(0, 2 * np.pi, 2001))
        worst = max(abs(amplification(method, z) - np.exp(z)) for z in circle)
        assert worst <= TOL, (method, radius, worst)


def test_a_runs_stop_record_keeps_the_advisories_and_the_run_completes(tmp_path):
    """The flexible link bent past its small-deflection range in a scenario: the run completes
    (an advisory is not an error) and the MCAP file's stop record lists the advisory."""
    import json

    import cosim
    from cosim.recording.reader import read_metadata
    scenario = tmp_path / "bend.toml"
    scenario.write_text('connections = ["push.r -> plant.V"]\n[run]\nstop_time = 0.4\n'
                        '[units.plant]\nplant = "flexible_link"\n'
                        '[units.push]\ntype = "step"\n'
                        'parameters = { initial = 60.0, final = -60.0, time = 0.2 }\n')
    result = cosim.run(scenario, output=tmp_path / "bend.mcap")
    assert result.status == "completed", result.reason
    notes = json.loads(read_metadata(tmp_path / "bend.mcap")["stop"]["advisories"])
    assert list(notes) == ["plant"] and notes["plant"][0].startswith("tip_deflection = 0.07")
