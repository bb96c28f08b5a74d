"""Plant geometry (fmu_src.model.geometry): the declarations of the five plants against hand
formulas of their kinematics and against their own outputs (tips), the checks of the
declaration API, deviations and the geometry outputs of the FMU export."""

import casadi as ca
import numpy as np
import pytest

from fmu_src.model.lagrange import PlantBuilder
from fmu_src.plants import load_plant

RNG = np.random.default_rng(7)


def _state(model, **values):
    x = np.zeros(model.nx)
    for name, value in values.items():
        x[model.state_names.index(name)] = value
    return x


def _outputs(model, x):
    h = np.array(model.function("h")(x, model.parameter_values)).ravel()
    return dict(zip([o.signal.name for o in model.outputs], h))


def _clamped_free(lam, xi):
    """Textbook clamped-free mode cosh − cos − σ (sinh − sin), scaled to 1 at the tip."""
    sigma = (np.cosh(lam) + np.cos(lam)) / (np.sinh(lam) + np.sin(lam))
    def raw(s):
        return np.cosh(lam * s) - np.cos(lam * s) - sigma * (np.sinh(lam * s) - np.sin(lam * s))
    return raw(xi) / raw(1.0)


def test_flexible_link_beam_is_the_assumed_modes_deflection_turned_by_the_hub():
    model = load_plant("flexible_link", modes=2, drive="torque")
    lam = [1.8751040687119611, 4.6940911329741745]  # roots of cosh λ cos λ = −1
    for _ in range(5):
        theta, q1, q2 = RNG.uniform(-2, 2), RNG.uniform(-0.05, 0.05), RNG.uniform(-0.01, 0.01)
        x = _state(model, theta=theta, q1=q1, q2=q2)
        g = model.geometry(x)
        beam = g["beam"]
        xi = np.linspace(0, 1, len(beam))
        w = _clamped_free(lam[0], xi) * q1 + _clamped_free(lam[1], xi) * q2
        along = 0.7 * xi
        expected = np.column_stack([along * np.cos(theta) - w * np.sin(theta),
                                    along * np.sin(theta) + w * np.cos(theta), 0 * xi])
        np.testing.assert_allclose(beam, expected, atol=1e-12)
        np.testing.assert_allclose(g["beam_undeflected"][:, :2],
                                   np.column_stack([along * np.cos(theta),
                                                    along * np.sin(theta)]), atol=1e-14)
        # the drawn tip, turned back by the hub angle, is (l, tip_deflection)
        c, s = np.cos(theta), np.sin(theta)
        tip = np.array([[c, s], [-s, c]]) @ beam[-1, :2]
        np.testing.assert_allclose(tip, [0.7, _outputs(model, x)["tip_deflection"]], atol=1e-13)


def test_continuum_backbone_ends_at_the_tip_outputs_and_actuators_have_v_s_lengths():
    model = load_plant("continuum_robot")
    l = model.parameter("l").value
    for _ in range(5):
        s = RNG.uniform(0.2, 0.35, 3)
        theta = RNG.uniform(-0.02, 0.02, 3)
        x = _state(model, **{f"s{i + 1}": s[i] for i in range(3)},
                   **{f"theta{i + 1}": theta[i] for i in range(3)})
        g, h = model.geometry(x), _outputs(model, x)
        for i in range(3):  # drawn (x, y) = (n1, −n3): the rod centres are the tip outputs
            np.testing.assert_allclose(g["backbone"][i + 1, :2],
                                       [h[f"tip{i + 1}_x"], -h[f"tip{i + 1}_z"]], atol=1e-14)
            np.testing.assert_allclose(g["masses"][i, :2], g["backbone"][i + 1, :2])
            np.testing.assert_allclose(np.linalg.norm(np.diff(g[f"rod{i + 1}"], axis=0)), l)
        # actuator k of section i: s_i ± (l/2) θ_i, the elongations in V, to first order
        for name, sign in (("actuator1", 1), ("actuator2", -1)):
            lengths = np.linalg.norm(np.diff(g[name], axis=0), axis=1)
            np.testing.assert_allclose(lengths, s + sign * l / 2 * theta, atol=2e-4 * l)


def test_serial_arm_links_end_at_its_tip_and_rest_on_the_motor_angles_undeflected():
    model = load_plant("serial_flexible_joint")
    q1, q2, t1, t2 = RNG.uniform(-0.7, 0.7, 4)
    g = model.geometry(_state(model, q1=q1, q2=q2, theta1=t1, theta2=t2))
    h = _outputs(model, _state(model, q1=q1, q2=q2, theta1=t1, theta2=t2))
    np.testing.assert_allclose(g["links"][-1, :2], [h["tip_x"], h["tip_y"]], atol=1e-14)
    l1, l2 = model.parameter("l1").value, model.parameter("l2").value
    elbow = l1 * np.array([np.sin(t1), -np.cos(t1)])
    np.testing.assert_allclose(g["links_undeflected"][-1, :2],
                               elbow + l2 * np.array([np.sin(t1 + t2), -np.cos(t1 + t2)]))


def test_vsj_pivot_sits_at_n_theta_s_on_the_lever_and_the_spring_spans_phi():
    model = load_plant("variable_stiffness_joint")
    q, tp, ts = 0.3, 0.1, 1.2
    g = model.geometry(_state(model, q=q, theta_p=tp, theta_s=ts))
    n, omega = model.parameter("n").value, model.parameter("Omega").value
    np.testing.assert_allclose(g["pivot"][0, :2], n * ts * np.array([np.cos(tp), np.sin(tp)]))
    np.testing.assert_allclose(g["lever"][-1, :2], omega * np.array([np.cos(tp), np.sin(tp)]))
    np.testing.assert_allclose(np.arctan2(g["link"][-1, 1], g["link"][-1, 0]), q)
    ends = g["spring"][[0, -1], :2]
    np.testing.assert_allclose(np.arctan2(ends[:, 1], ends[:, 0]), [tp, q])


def test_flexible_joint_link_hangs_from_the_axis_at_q():
    model = load_plant("flexible_joint")
    g = model.geometry(_state(model, q=0.4, qm=0.1))
    np.testing.assert_allclose(g["link"][-1, :2], [np.sin(0.4), -np.cos(0.4)])
    np.testing.assert_allclose(g["link_undeflected"][-1, :2], [np.sin(0.1), -np.cos(0.1)])


def test_the_exported_geometry_uses_the_true_plant_and_can_be_outputs():
    from fmu_src.export.build import exported_model
    model = load_plant("flexible_joint")
    plain, extended = exported_model(model), exported_model(model, geometry_outputs=True)
    names = [o.signal.name for o in extended.outputs]
    assert not any(n.startswith("geometry.") for n in (o.signal.name for o in plain.outputs))
    assert names[len(model.outputs):len(model.outputs) + 3] == [
        "geometry.axis.x0", "geometry.axis.y0", "geometry.axis.z0"]
    x = _state(model, q=0.4, qm=0.1)
    p = np.array(extended.parameter_values)
    h = dict(zip(names, np.array(extended.function("h")(x, p)).ravel()))
    link = extended.geometry(x, p)["link"]
    assert (h["geometry.link.x1"], h["geometry.link.y1"]) == tuple(link[1, :2])
    # the geometry of the exported model is that of the true plant, P + delta.P
    fl = exported_model(load_plant("flexible_link", drive="torque"))
    p = np.array(fl.parameter_values)
    p[[prm.name for prm in fl.parameters].index("delta.l")] = 0.1
    beam = fl.geometry(np.zeros(fl.nx), p)["beam"]
    np.testing.assert_allclose(beam[-1], [0.8, 0.0, 0.0])


def _builder():
    b = PlantBuilder("toy", "a toy")
    q = b.coordinate("q", "rad", "angle")
    b.T = 0.5 * q.vel ** 2
    return b, q


def test_declarations_are_checked():
    b, q = _builder()
    with pytest.raises(ValueError, match="unit must be a length unit"):
        b.polyline("arm", [(0, 0), (ca.cos(q.pos), 0)], "arm", unit="rad")
    with pytest.raises(ValueError, match="point 1 has 4 coordinates"):
        b.polyline("arm", [(0, 0), (1, 2, 3, 4)], "arm")
    with pytest.raises(ValueError, match="needs at least 2"):
        b.polyline("arm", [(0, 0)], "arm")
    b.polyline("arm", [(0, 0), (ca.cos(q.pos), ca.sin(q.pos))], "arm", unit="mm",
               undeflected="rest")
    with pytest.raises(ValueError, match="undeflected shape 'rest' must be a declared "
                                         "polyline of 2 points"):
        b.derive()
    b.polyline("rest", [(0, 0), (1, 0)], "rest")
    with pytest.raises(ValueError, match="depends on state 'q', which no output gives"):
        b.derive()
    b.output("q", q.pos, "rad", "angle")
    model = b.derive()
    np.testing.assert_allclose(model.geometry([np.pi / 2, 0])["arm"][1], [0, 1e-3, 0],
                               atol=1e-18)  # declared in mm, stored in metres
