"""The generalized plant P of the H-infinity design (thesis Fig. 3.1 / Fig. 3.5, section 5.5.2), built with
``control.interconnect`` from named blocks.

Blocks and signals (everything below is the *scaled* problem that ``control.hinfsyn`` sees)::

    w = [w_road_fl..rr, w_ax, w_ay, n_<measurement> ...]      exogenous, each of unit size
    u = [u_damp_fl..rr, u_arb_front, u_arb_rear]              commands in units of ``force_scale``
    z = [z_heave_acc, z_roll, z_roll_rate, z_roll_acc, z_pitch, z_pitch_rate, z_u_* ...]   weighted errors
    y = [y_<state> ..., y_a_x, y_a_y]                         measurements divided by their noise level

* car: :func:`plant.linear_model.full_car_model` with ``nominal_damping=True`` (5.4): the damper inputs are the
  deviations c_u zdef' from the nominal force c^0 zdef' (which lives in A).
* actuators: a first-order lag 1/(tau s + 1) on each of the six forces (damper tau, ARB tau), so the controller
  commands go through them as on the real car; the command is scaled, F = force_scale * u.
* road: the thesis bounds z_r by W_d = 0.05 m (5.12).  The car also needs z_r' (the tyre damping), so the road
  at each wheel is modelled as W_d * w filtered by a first-order low-pass w_r/(s + w_r); then z_r and
  z_r' = w_r (W_d w - z_r) come from the same state and are consistent (an independent z_r' disturbance would
  let the synthesis fight a road that cannot exist).  The four wheels are independent (no wheelbase delay).
* common-mode heave road (issue 11, opt-in with ``heave_road_bound`` > 0): one more input w_road_heave, shaped by
  its own low-pass w_h/(s + w_h) with the corner below the body resonance (road velocity white above it, as an
  ISO 8608 road's), added to the road at all four wheels.  Its heave peak sits at the body resonance, where a
  damper helps; the per-corner road's sits at the tyre-hop invariant point, where none does
  (``benchmarks/results/hinf-road-shaping.md``).
* common-mode roll road (opt-in with ``roll_road_bound`` > 0): one more input w_road_roll through the same
  low-pass as the heave road, added to the left wheels' road and subtracted from the right ones', so the
  road-induced roll (the one-sided bumps) peaks at the roll resonance as the heave road's heave does.
* a_x, a_y: measured disturbances (5.5.2): inputs of the car and, through their own small sensor noise,
  measurements handed to the controller (feed-forward).
* static a_y feed-forward (issue 11, opt-in with ``ay_feedforward``): the ARB forces that hold the car level in a
  steady turn, U_y a_y (the LQR's equilibrium, :func:`controllers.lqr.feedforward_maps`: zero roll, zero damper
  force, the roll moment shared front / rear), are added to the ARB commands ahead of their actuators, so the
  synthesis designs the feedback around a car that already leans no more in a steady turn.  The controller
  adds the same U_y to its a_y measurement (``ay_feedforward_gain``); the feedback's effort weight sees only its
  own part.  (In the design model the feed-forward reads the true a_y; the controller reads the measured one.)
* noise: W_n (5.13) on every measured state; the measurement is divided by the noise level so every noise
  channel enters y with unit gain (D21 = [*, I], full row rank) and y is dimensionless.
* performance: W_k (5.11, second-order ISO 2631 approximation) on the heave acceleration, first-order (3.31)
  weights on roll, roll rate, roll acceleration, pitch and pitch rate, each divided by the signal's nominal
  size; a static weight on the four suspension deflections (travel to the bump stops); W_u (5.10)-type high-pass
  weights on the commands, scaled by the actuator limits, with the damper and
  ARB bandwidths.

Scaling: forces enter in units of ``force_scale`` (~1e3 N), measurements in units of their noise, disturbances
in units of their bound, so the entries of P are O(1e-3 .. 1e3) instead of 1e-4 .. 1e5.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import control
import numpy as np

from plant.linear_model import INPUT_NAMES, corner_matrix, full_car_model
from plant.params import VehicleParams
from plant.signals import CORNERS, STATE_NAMES, per_corner

from . import weights as W

RIGHT_CORNERS: tuple[str, ...] = ("fr", "rr")  # the roll road's sign is - here (left +)
ACTUATOR_FORCES: list[str] = list(INPUT_NAMES)  # F_damp_fl..rr, F_arb_front, F_arb_rear
CONTROL_INPUTS: list[str] = per_corner("u_damp") + ["u_arb_front", "u_arb_rear"]
ROAD_INPUTS: list[str] = per_corner("w_road")
ACC_INPUTS: list[str] = ["w_ax", "w_ay"]
MEASURED: list[str] = STATE_NAMES + ["a_x", "a_y"]  # what the H-inf controller reads (16)
NOISE_INPUTS: list[str] = [f"n_{m}" for m in MEASURED]
EXOGENOUS: list[str] = ROAD_INPUTS + ACC_INPUTS + NOISE_INPUTS
MEAS_OUTPUTS: list[str] = [f"y_{m}" for m in MEASURED]
PERF_SIGNALS: list[str] = ["heave_acc", "roll", "roll_rate", "roll_acc", "pitch", "pitch_rate"]
DEFL_OUTPUTS: list[str] = [f"z_defl_{c}" for c in CORNERS]
PERF_OUTPUTS: list[str] = [f"z_{s}" for s in PERF_SIGNALS] + DEFL_OUTPUTS + [f"z_{u}" for u in CONTROL_INPUTS]
#: weighting choices of the body accelerations (issue 11): the thesis's shapes or the ISO 2631-1 Annex A filters
HEAVE_WEIGHTINGS = ("thesis", "iso")          # (5.11) second-order W_k, or the Annex A W_k (6 states)
ROLL_ACC_WEIGHTINGS = ("first-order", "iso")  # (3.31), or the Annex A W_e (4 states)


@dataclass(frozen=True)
class FirstOrderSpec:
    """A (3.31) weight divided by a nominal size: W(s) = (s/M + w_B)/(s + w_B A) / scale."""

    scale: float          # nominal size of the signal [SI]; |W(0)| = 1/(A scale)
    high_gain: float      # M
    low_gain: float       # A
    bandwidth_hz: float   # w_B / (2 pi)

    def tf(self) -> control.TransferFunction:
        return W.first_order_weight(self.high_gain, self.low_gain, 2 * np.pi * self.bandwidth_hz) / self.scale


@dataclass(frozen=True)
class HinfWeights:
    """The one weight set of the H-infinity + CA design (all scenarios).  See controllers/hinf.py for reasons."""

    # W_k (5.11) on the heave acceleration, divided by this acceleration [m/s^2]
    heave_acc_scale: float = 0.1
    roll: FirstOrderSpec = FirstOrderSpec(scale=np.deg2rad(0.5), high_gain=2.0, low_gain=0.02, bandwidth_hz=0.7)
    roll_rate: FirstOrderSpec = FirstOrderSpec(scale=np.deg2rad(5.0), high_gain=2.0, low_gain=0.5, bandwidth_hz=3.0)
    roll_acc: FirstOrderSpec = FirstOrderSpec(scale=1.0, high_gain=2.0, low_gain=0.5, bandwidth_hz=3.0)
    pitch: FirstOrderSpec = FirstOrderSpec(scale=np.deg2rad(0.5), high_gain=2.0, low_gain=0.5, bandwidth_hz=1.0)
    pitch_rate: FirstOrderSpec = FirstOrderSpec(scale=np.deg2rad(5.0), high_gain=2.0, low_gain=0.5, bandwidth_hz=3.0)
    # suspension travel: static weight 1/deflection_scale on each deflection (keeps the car off its bump stops
    # when the ARBs hold the body level over a one-sided bump)
    deflection_scale: float = 0.015
    # optional low-frequency emphasis: 1/deflection_scale * (s + L w_c) / (s + w_c), L = this factor (1: static)
    deflection_low_frequency_factor: float = 1.0
    deflection_corner_hz: float = 1.0
    # W_u (5.10)-type weights: bandwidths [Hz], sizes [N], low-frequency factor (0.01 in (5.10))
    damper_bandwidth_hz: float = 30.0
    damper_force_scale: float = 150.0
    damper_low_frequency_factor: float = 1.0
    arb_bandwidth_hz: float = 5.0
    arb_force_scale: float = 3095.0
    arb_low_frequency_factor: float = 0.3
    # disturbances
    road_bound: float = W.ROAD_DISTURBANCE_WEIGHT     # (5.12) [m]
    road_bandwidth_hz: float = 10.0                   # road shaping filter w_r/(s + w_r)
    heave_road_bound: float = 0.0                     # common-mode heave road [m]; 0: no such input
    heave_road_bandwidth_hz: float = 0.5              # its shaping filter w_h/(s + w_h)
    roll_road_bound: float = 0.0                      # common-mode roll road [m], left + / right -; 0: none
    a_x_bound: float = 4.0                            # [m/s^2]
    a_y_bound: float = 7.0                            # [m/s^2]
    # measurement noise (5.13); a_x, a_y sensor noise is ours (an accelerometer, ~0.05 m/s^2)
    noise_angle: float = W.NOISE_ANGLE
    noise_heave: float = W.NOISE_HEAVE
    noise_wheel: float = W.NOISE_WHEEL
    noise_acc: float = 0.05
    # internal unit of the command forces [N]
    force_scale: float = 1000.0
    # ISO 2631 objectives (issue 11): which W_k on the heave acceleration, W_e on the roll acceleration (then
    # divided by roll_acc.scale), and W_e on the pitch acceleration divided by pitch_acc_scale (0: no output)
    heave_weighting: str = "thesis"
    roll_acc_weighting: str = "first-order"
    pitch_acc_scale: float = 0.0
    # run-time allocation (controllers.hinf): "thesis" = CA1 (+ CA2 with reallocate), "qp" = the four damper
    # forces closest to the request in the body-acceleration metric G^T diag(alloc) G + reg I (G: the design
    # model's heave/roll/pitch acceleration per actuator force), the ARB force lag made up by the dampers
    allocation: str = "thesis"
    alloc_heave: float = 1.0
    alloc_roll: float = 1.0
    alloc_pitch: float = 1.0
    alloc_reg: float = 0.05
    damper_boost: float = 1.0
    # the "qp" allocation's share s of the ARB force gap the dampers make up, faded to arb_lag_cornering at
    # |a_y| = arb_lag_gate [m/s^2] (controllers.allocation.arb_lag_share; gate <= 0: s everywhere); 1: M_dd^-1 M_da
    arb_lag_share: float = 1.0
    arb_lag_gate: float = 0.0
    arb_lag_cornering: float = 1.0
    # static a_y feed-forward on the ARB commands (module docstring); False: none
    ay_feedforward: bool = False
    # synthesis: the central (minimum-entropy) controller at gamma = gamma_relax * the smallest certified gamma;
    # 1 = the thesis's near-optimal design, larger = closer to the H2 (LQG) design of the same plant
    gamma_relax: float = 1.0
    # modal blend (controllers.hinf.modal_blend): overrides of this weight set for a second design whose
    # left-right *mean* damper requests replace this design's (the heave / pitch half of the car); None: one design
    modal_heave: dict | None = None

    def as_dict(self) -> dict:
        """The weight set as plain data; each opt-in field (heave road, roll road, a_y feed-forward,
        ``gamma_relax``, the deflection weight's low-frequency factor, the ARB-lag share, the modal blend's heave
        half) only when it is on, so the designs made before it existed keep their hashes."""
        d = asdict(self)
        if self.heave_road_bound <= 0:
            del d["heave_road_bound"], d["heave_road_bandwidth_hz"]
        if self.roll_road_bound <= 0:
            del d["roll_road_bound"]
        if self.gamma_relax == 1.0:
            del d["gamma_relax"]
        if self.deflection_low_frequency_factor == 1.0:
            del d["deflection_low_frequency_factor"], d["deflection_corner_hz"]
        if not self.ay_feedforward:
            del d["ay_feedforward"]
        if self.arb_lag_share == 1.0 and self.arb_lag_cornering == 1.0:
            del d["arb_lag_share"], d["arb_lag_gate"], d["arb_lag_cornering"]
        if self.modal_heave is None:
            del d["modal_heave"]
        return d

    def exogenous(self) -> list[str]:
        """The exogenous inputs w of this weight set, in the plant's order."""
        return (EXOGENOUS + (["w_road_heave"] if self.heave_road_bound > 0 else [])
                + (["w_road_roll"] if self.roll_road_bound > 0 else []))

    @classmethod
    def from_dict(cls, data: dict) -> "HinfWeights":
        """The inverse of :meth:`as_dict` (nested FirstOrderSpec dicts; unknown keys rejected)."""
        kw = {}
        for k, v in data.items():
            if k not in cls.__dataclass_fields__:
                raise ValueError(f"unknown H-inf weight {k!r}")
            if k == "modal_heave":  # overrides in this same JSON form, checked when the heave half is built
                kw[k] = None if v is None else dict(v)
            else:
                kw[k] = FirstOrderSpec(**v) if isinstance(v, dict) else v
        return cls(**kw)

    def perf_signals(self) -> list[str]:
        """The weighted body signals of this weight set (``pitch_acc`` only with ``pitch_acc_scale`` > 0)."""
        return PERF_SIGNALS + (["pitch_acc"] if self.pitch_acc_scale > 0 else [])

    def perf_outputs(self) -> list[str]:
        """The performance outputs z of this weight set, in the plant's order."""
        return [f"z_{s}" for s in self.perf_signals()] + DEFL_OUTPUTS + [f"z_{u}" for u in CONTROL_INPUTS]

    def noise_levels(self) -> np.ndarray:
        """Noise level of each of :data:`MEASURED` (the measurement scaling)."""
        lv = {"heave": self.noise_heave, "heave_rate": self.noise_heave,
              "roll": self.noise_angle, "roll_rate": self.noise_angle,
              "pitch": self.noise_angle, "pitch_rate": self.noise_angle,
              "a_x": self.noise_acc, "a_y": self.noise_acc}
        return np.array([lv.get(m, self.noise_wheel) for m in MEASURED])


def _gain_block(gains, inputs, outputs, name):
    return control.ss(np.zeros((0, 0)), np.zeros((0, len(inputs))), np.zeros((len(outputs), 0)),
                      np.diag(np.asarray(gains, float)), inputs=inputs, outputs=outputs, name=name)


def _named_ss(tf, inp, out, name):
    sys = control.ss(tf)
    return control.ss(sys.A, sys.B, sys.C, sys.D, inputs=[inp], outputs=[out], name=name)


def ay_feedforward_gain(p: VehicleParams) -> np.ndarray:
    """ARB forces [front, rear] per unit lateral acceleration [N / (m/s^2)] that hold the design model level in a
    steady turn: zero roll, zero damper force, the roll moment shared equally (the LQR's a_y equilibrium)."""
    from .lqr import feedforward_maps

    car = full_car_model(p, nominal_damping=True)
    B = np.asarray(car.B)
    labels = list(car.input_labels)
    Bf = B[:, [labels.index(f) for f in ACTUATOR_FORCES]]
    Bm = B[:, [labels.index("a_x"), labels.index("a_y")]]
    _, U = feedforward_maps(p, np.asarray(car.A), Bf, Bm, 0.5)
    return U[4:6, 1].copy()


def generalized_plant(p: VehicleParams, w: HinfWeights = HinfWeights()) -> control.StateSpace:
    """The generalized plant P (Fig. 3.5) of the H-infinity + CA design, scaled.

    Parameters
    ----------
    p
        Vehicle parameters of the design model.
    w
        Weight set.

    Returns
    -------
    control.StateSpace
        Inputs ``w.exogenous()`` (:data:`EXOGENOUS`, plus ``w_road_heave`` with a common-mode heave road) +
        :data:`CONTROL_INPUTS`, outputs :data:`PERF_OUTPUTS` + :data:`MEAS_OUTPUTS`
        (the order ``control.hinfsyn`` expects: nmeas = 16, ncon = 6).
    """
    car = full_car_model(p, nominal_damping=True)
    blocks = [car]
    # actuators: F = force_scale / (tau s + 1) * u  (5.2.1)
    taus = [p.damper_tau] * 4 + [p.arb_tau] * 2
    arbs = CONTROL_INPUTS[4:6]
    for u, f, tau in zip(CONTROL_INPUTS, ACTUATOR_FORCES, taus):
        cmd = f"{u}_cmd" if w.ay_feedforward and u in arbs else u
        blocks.append(_named_ss(control.tf([w.force_scale], [tau, 1.0]), cmd, f, f"act_{f}"))
    if w.ay_feedforward:  # ARB command = feedback + U_y a_y (in force_scale units)
        gains = ay_feedforward_gain(p) / w.force_scale
        blocks.append(control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((2, 0)), gains.reshape(2, 1),
                                 inputs=["a_y"], outputs=[f"ff_{u}" for u in arbs], name="ay_feedforward"))
        for u in arbs:
            blocks.append(control.summing_junction([u, f"ff_{u}"], f"{u}_cmd", name=f"{u}_sum"))
    # road shaping: x' = -w_r x + w_r W_d w; z_r = x; z_r' = w_r (W_d w - x)
    wr = 2 * np.pi * w.road_bandwidth_hz
    common = [(name, bound) for name, bound in (("heave", w.heave_road_bound), ("roll", w.roll_road_bound))
              if bound > 0]
    own = "_own" if common else ""  # with a common-mode road, each wheel's road is its own plus the common ones
    for c in CORNERS:
        blocks.append(control.ss([[-wr]], [[wr * w.road_bound]], [[1.0], [-wr]], [[0.0], [wr * w.road_bound]],
                                 inputs=[f"w_road_{c}"], outputs=[f"road_z_{c}{own}", f"road_v_{c}{own}"],
                                 name=f"road_{c}"))
    wh = 2 * np.pi * w.heave_road_bandwidth_hz
    for name, bound in common:
        blocks.append(control.ss([[-wh]], [[wh * bound]], [[1.0], [-wh]], [[0.0], [wh * bound]],
                                 inputs=[f"w_road_{name}"], outputs=[f"road_z_{name}", f"road_v_{name}"],
                                 name=f"road_{name}"))
    if common:
        for c in CORNERS:
            for q in ("z", "v"):
                terms = [f"road_{q}_{c}_own"] + [
                    ("-" if name == "roll" and c in RIGHT_CORNERS else "") + f"road_{q}_{name}" for name, _ in common]
                blocks.append(control.summing_junction(terms, f"road_{q}_{c}", name=f"road_{q}_{c}_sum"))
    blocks.append(_gain_block([w.a_x_bound, w.a_y_bound], ACC_INPUTS, ["a_x", "a_y"], "acc_bound"))
    # measurements y = m / noise + n  (5.13)
    noise = w.noise_levels()
    for m, nl in zip(MEASURED, noise):
        blocks.append(control.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), [[1.0 / nl, 1.0]],
                                 inputs=[m, f"n_{m}"], outputs=[f"y_{m}"], name=f"sensor_{m}"))
    # performance weights
    if w.heave_weighting not in HEAVE_WEIGHTINGS or w.roll_acc_weighting not in ROLL_ACC_WEIGHTINGS:
        raise ValueError(f"heave_weighting in {HEAVE_WEIGHTINGS}, roll_acc_weighting in {ROLL_ACC_WEIGHTINGS}")
    perf = {
        "heave_acc": (W.wk_second_order() if w.heave_weighting == "thesis"  # (5.11)
                      else W.iso2631_design_filter("Wk")) / w.heave_acc_scale,  # ISO 2631-1 Annex A
        "roll": w.roll.tf(), "roll_rate": w.roll_rate.tf(),
        "roll_acc": (w.roll_acc.tf() if w.roll_acc_weighting == "first-order"  # (3.31)
                     else W.iso2631_design_filter("We") / w.roll_acc.scale),
        "pitch": w.pitch.tf(), "pitch_rate": w.pitch_rate.tf(),
    }
    if w.pitch_acc_scale > 0:
        perf["pitch_acc"] = W.iso2631_design_filter("We") / w.pitch_acc_scale
    for s, tf in perf.items():
        blocks.append(_named_ss(tf, s, f"z_{s}", f"W_{s}"))
    # suspension deflection zdef = T [z, theta, phi] - z_t (4.2), weighted statically
    T = corner_matrix(p)
    Dm = np.zeros((4, 14))
    Dm[:, [0, 2, 4]] = T
    Dm[:, 6:10] = -np.eye(4)
    if w.deflection_low_frequency_factor == 1.0:
        blocks.append(control.ss(np.zeros((0, 0)), np.zeros((0, 14)), np.zeros((4, 0)), Dm / w.deflection_scale,
                                 inputs=list(STATE_NAMES), outputs=DEFL_OUTPUTS, name="W_defl"))
    else:  # (s + L w_c) / (s + w_c) on each deflection: L times heavier below w_c (a bump's slow travel)
        wc, L = 2 * np.pi * w.deflection_corner_hz, w.deflection_low_frequency_factor
        I4 = np.eye(4)
        blocks.append(control.ss(-wc * I4, Dm / w.deflection_scale, (L - 1.0) * wc * I4, Dm / w.deflection_scale,
                                 inputs=list(STATE_NAMES), outputs=DEFL_OUTPUTS, name="W_defl"))
    # control effort (5.10): the weighted signal is the command in units of the actuator size
    for i, u in enumerate(CONTROL_INPUTS):
        damper = i < 4
        wb = 2 * np.pi * (w.damper_bandwidth_hz if damper else w.arb_bandwidth_hz)
        size = w.damper_force_scale if damper else w.arb_force_scale
        lf = w.damper_low_frequency_factor if damper else w.arb_low_frequency_factor
        tf = W.control_effort_weight_low_frequency(wb, size / w.force_scale, lf)
        blocks.append(_named_ss(tf, u, f"z_{u}", f"W_{u}"))
    outputs = w.perf_outputs() + MEAS_OUTPUTS
    P = control.interconnect(
        blocks, inplist=w.exogenous() + CONTROL_INPUTS, outlist=outputs,
        inputs=w.exogenous() + CONTROL_INPUTS, outputs=outputs, name="P",
        check_unused=False,
    )
    return control.ss(P)


def dimensions(w: HinfWeights | None = None) -> dict:
    """Sizes of the signal groups: nw, nu, nz, ny (nz of the weight set ``w``, default the thesis structure)."""
    nz = len(w.perf_outputs()) if w is not None else len(PERF_OUTPUTS)
    nw = len(w.exogenous()) if w is not None else len(EXOGENOUS)
    return {"nw": nw, "nu": len(CONTROL_INPUTS), "nz": nz, "ny": len(MEAS_OUTPUTS)}


__all__ = ["HinfWeights", "FirstOrderSpec", "generalized_plant", "ay_feedforward_gain", "dimensions", "EXOGENOUS",
           "CONTROL_INPUTS", "PERF_OUTPUTS", "MEAS_OUTPUTS", "MEASURED", "ROAD_INPUTS", "ACC_INPUTS", "NOISE_INPUTS"]
