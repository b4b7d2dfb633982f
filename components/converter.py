"""Hydrodynamic torque converters with a lock-up clutch (docs/models/torque_converter.md).

Two variants share the quadrant handling and the lock-up clutch:

* ``TorqueConverter``: Kotwicki's static model (Kotwicki 1982; eqs. C1-C5),
* ``TorqueConverterCK``: capacity factor and torque ratio over speed ratio
  (eqs. C6-C7).

Ports (the converter is algebraic: it takes both speeds and returns both
torques, direct feedthrough declared): ``pump`` (flow in: ``pump.tau`` is the
torque the converter takes from the engine, ``pump.tau * pump.w`` the power
entering) and ``turbine`` (flow out: ``turbine.tau`` drives the gearbox input,
``turbine.tau * turbine.w`` the power leaving). Input ``lockup`` in 0..1
commands the lock-up clutch.

**All four speed quadrants, no division by zero** (eqs. C8-C10). The fluid torques are
homogeneous of degree 2 in the speeds and odd, ``T(-w_p, -w_t) = -T(w_p, w_t)``.
With ``w_p >= 0`` (after that flip):

* ``0 <= w_t <= w_p`` (drive): the variant's own law in the speed ratio
  ``SR = w_t / w_p`` (evaluated only for ``w_p > 0``; the origin gives 0);
* ``w_t > w_p >= 0`` (reverse flow, overrun, engine braking): the turbine
  acts as the pump. ``T_p = T_t = -reverse_capacity * P(w_t, w_p)`` with
  ``P(a, b)`` the drive-mode pump torque for pump speed ``a`` and turbine
  speed ``b`` (roles exchanged) and torque ratio 1 (the stator free-wheels).
  Continuous at ``SR = 1`` because the drive-mode torque vanishes there;
* ``w_t < 0 <= w_p`` (turbine turned backwards, e.g. rolling back in drive):
  ``T_p = P0 w_p^2 + rc P0 w_t^2``, ``T_t = T0 w_p^2 + rc P0 w_t^2`` with
  ``P0``, ``T0`` the stall pump and turbine coefficients: continuous with
  the stall point (``w_t = 0``) and with the reverse-flow branch at ``w_p = 0``.

Every branch dissipates: ``T_p w_p - T_t w_t >= 0`` (tested).

**Lock-up clutch** (eqs. C11-C12; Dupont et al. 2002): friction torque
``T_c = clamp(k theta + d (w_p - w_t), -C, C)`` with capacity
``C = lockup * lockup_capacity``, acting on both ports (taken from the pump,
delivered to the turbine). ``theta`` is the clutch's elastic slip angle (a
state) of an elasto-plastic friction element with a viscoplastic
regularisation: ``dtheta/dt = w_p - w_t`` while ``k |theta| <= C`` (the
clutch sticks: the spring ``k`` is the stiffness of the "locked" clutch, the
damper ``d`` its damping), and beyond the capacity the plastic flow
``(k |theta| - C) sign(theta) / (k t_p)`` is taken off, ``t_p =
PLASTIC_TIME`` = 2 ms: slipping at the capacity the spring stands just beyond
it (by ``k t_p`` times the slip rate's excess) while the torque, clamped, is
exactly ``C sign``; when the capacity falls (the clutch opens) the spring
relaxes onto it within a few ``t_p``, the torque following the capacity at
once; with the clutch open (``C = 0``) ``theta`` relaxes to 0. The
derivative is continuous in ``theta`` and ``C`` (a variable-step solver of
the whole system, ``cosim.monolithic``, follows an engagement and a release
with a ramped capacity; a hard stick/slip switch there chatters along the
moving limit). Output ``lockup_state``: 0 open, 1 slipping, 2 locked.

Why a spring-damper and not a rigid lock: the converter is coupled to the
engine inertia (its pump side) and the gearbox input inertia (its turbine
side) across FMU boundaries, explicitly at the communication step h. For
the relative motion ``dw = w_p - w_t`` with reduced inertia
``J_r = J_e J_t / (J_e + J_t)`` the explicit (Jacobi) coupling is the map
``dw' = dw - h/J_r (k theta + d dw)``, ``theta' = theta + h dw``, stable iff
``h k < d < 2 J_r / h + h k / 2`` (eq. C14). The defaults ``k = 5000 N m/rad``,
``d = 30 N m s/rad`` satisfy it with margin for h = 1 ms and engine inertia
0.15..0.2 kg m^2, turbine-side inertia 0.05..0.1 kg m^2 (J_r 0.0375..0.067:
``5 < 30 < 77``); ``omega h = sqrt(k/J_r) h = 0.27..0.37``. Measured
spectral radius of one 1 ms communication step of the relative mode, worst
of the four inertia corners: 0.79 (Jacobi), 0.81 (Gauss-Seidel engine ->
converter -> gearbox), 0.82 (converter first), i.e. a slip oscillation
decays by 1e-3 within about 30 steps (``tests/test_converter.py`` checks
these maps and a coupled time-domain run). Larger ``k`` with the same ``d``
loses the Jacobi margin (``d = h k`` is neutral). At full engine torque
(300 N m) the locked clutch twists 0.06 rad.

**Shadow inertias** (``components.shadow``; a scenario's ``algorithm: shadow_inertias``): with
``pump.J``/``pump.a`` and ``turbine.J``/``turbine.a`` connected (from the engine and the gearbox
input) the converter integrates copies of the engine's and the turbine side's inertias over each
step, driven by its own torques, instead of holding the two speeds, and publishes the step means
of its port torques and powers: the damper's mode is then solved inside this FMU, and the drive
cycles step the drive line at 20 ms (``scenarios/udds.yaml``). The RK4 sub-step then follows the
stiffness (``substep_limit``).

**Energies** (state ``E_loss``; outputs ``energy_loss``, ``potential_energy``):
``T_p w_p - T_t w_t = power_loss + d/dt(k theta^2/2)`` exactly (eq. C15); when the clutch
opens, the spring energy released by the plastic flow goes into ``E_loss``. So pump work in = turbine work out + ``energy_loss`` + the change of
``potential_energy`` (``cosim.energy``).
"""
from __future__ import annotations

import math

from . import maps, shadow
from . import quantities as q
from .declare import Component, Input, Output, Parameter, ParameterError, RotationalPort, State, state_indices
from .jacobian import fastest_eigenvalue

RPM = math.pi / 30.0
_DEPS = ("lockup", "pump.w", "turbine.w")


class _ConverterBase(Component):
    """Quadrant handling, lock-up clutch and outputs shared by both converter variants."""

    #: Relaxation time of the lock-up clutch's plastic flow (class docstring): short against the
    #: lock-up command's ramps (0.1 s and more) and the driveline's modes.
    PLASTIC_TIME = 2e-3
    #: Largest RK4 sub-step: the plastic flow's rate 1 / PLASTIC_TIME (lambda h = 1); the rest is not
    #: stiff (the speeds are held inputs, the slip angle grows at the held slip).
    MAX_SUBSTEP = PLASTIC_TIME
    #: A relaxed slip angle (the clutch open) whose spring torque is below this [N m] is set to 0.
    SNAP_TORQUE = 1e-6
    #: With shadows: RK4 sub-step times the damper's or the fluid slip's rate (phase error per sub-step
    #: ~ 0.7^5 / 120 = 1.4e-3 rad on the damper mode).
    ACCURACY = 0.7
    #: No mode attributes: nothing to save to undo a step.
    MODES = ()
    DEFAULT_EXPERIMENT = {"start_time": 0.0, "stop_time": 1.0, "step_size": 1e-3}

    PORTS = (
        RotationalPort("pump", "in", "tau", "impeller, driven by the engine", depends_on=_DEPS, shadow=True),
        RotationalPort("turbine", "out", "tau", "turbine, drives the gearbox input", depends_on=_DEPS, shadow=True),
    )
    INPUTS = (Input("lockup", q.DIMENSIONLESS, "Lock-up clutch command (0 open .. 1 full capacity)", 0.0, 0.0, 1.0),)
    COMMON_PARAMETERS = (
        Parameter("reverse_capacity", 1.0, "Capacity in reverse flow (turbine faster than pump) relative to drive",
                  q.DIMENSIONLESS, 0.0, 5.0),
        Parameter("lockup_capacity", 500.0, "Lock-up clutch torque capacity at lockup = 1", q.TORQUE, 0.0, 1e4,
                  tunable=True),
        Parameter("lockup_stiffness", 5000.0, "Stiffness of the locked clutch (slip-angle spring)",
                  q.ROTATIONAL_STIFFNESS, 1.0, 1e7),
        Parameter("lockup_damping", 30.0, "Damping of the locked clutch", q.ROTATIONAL_DAMPING, 0.0, 1e5),
    )
    STATES = (State("lockup_slip_angle", q.ANGLE, "Elastic slip angle of the lock-up clutch", 0.0, limit=1e3),
              State("E_loss", q.ENERGY, "Energy dissipated (fluid path + lock-up clutch) since the start", 0.0,
                    limit=1e15)) + shadow.states(PORTS)
    OUTPUTS = (
        Output("speed_ratio", q.DIMENSIONLESS, "w_t / w_p (0 when the pump stands)",
               depends_on=("pump.w", "turbine.w")),
        Output("torque_ratio", q.DIMENSIONLESS, "Fluid torque ratio T_t / T_p (1 when T_p = 0)",
               depends_on=("pump.w", "turbine.w")),
        Output("efficiency", q.DIMENSIONLESS, "Power out / power in (0 when no power enters)", depends_on=_DEPS),
        Output("fluid_pump_torque", q.TORQUE, "Pump torque of the fluid path", depends_on=("pump.w", "turbine.w")),
        Output("fluid_turbine_torque", q.TORQUE, "Turbine torque of the fluid path",
               depends_on=("pump.w", "turbine.w")),
        Output("clutch_torque", q.TORQUE, "Lock-up clutch torque", depends_on=_DEPS),
        Output("slip", q.ANGULAR_VELOCITY, "w_p - w_t", depends_on=("pump.w", "turbine.w")),
        Output("power_loss", q.POWER, "Power dissipated (fluid + clutch; excludes the clutch spring's storage)",
               depends_on=_DEPS),
        # Mode indicators as Reals (0/1/2): plotted and recorded like any other output.
        Output("coupling_mode", q.DIMENSIONLESS, "0 converter mode, 1 coupling mode, -1 reverse flow",
               depends_on=("pump.w", "turbine.w")),
        Output("lockup_state", q.DIMENSIONLESS, "Lock-up clutch: 0 open, 1 slipping, 2 locked", depends_on=_DEPS),
        Output("energy_loss", q.ENERGY, "Energy dissipated since the start (integral of power_loss + clutch release)"),
        Output("potential_energy", q.ENERGY, "Elastic energy in the lock-up clutch spring k theta^2/2"),
    )

    # -------------------------------------------------------------- to be provided
    def drive(self, wp, wt):
        """Drive-mode torques (T_p, T_t, mode) for w_p > 0, 0 <= w_t <= w_p."""
        raise NotImplementedError

    def stall_coefficients(self):
        """(P0, T0): T_p = P0 w_p^2, T_t = T0 w_p^2 at stall (w_t = 0)."""
        raise NotImplementedError

    def setup(self):
        self._shadow = shadow.ShadowPorts(self.PORTS, self.STATES)
        self._p0, self._t0 = self.stall_coefficients()
        self._fluid_key, self._fluid_value = None, None

    # -------------------------------------------------------------- fluid path
    def fluid(self, wp, wt):
        """Fluid torques (T_p, T_t, mode) in all four quadrants (see the module docstring)."""
        if wp < 0.0 or (wp == 0.0 and wt < 0.0):
            tp, tt, mode = self.fluid(-wp, -wt)
            return -tp, -tt, mode
        if wt >= 0.0:
            if wt <= wp:
                if wp == 0.0:
                    return 0.0, 0.0, 1
                return self.drive(wp, wt)
            # reverse flow: the turbine drives; roles exchanged, torque ratio 1
            tp = -self.reverse_capacity * self.drive(wt, wp)[0]
            return tp, tp, -1
        rc_term = self.reverse_capacity * self._p0 * wt * wt
        return self._p0 * wp * wp + rc_term, self._t0 * wp * wp + rc_term, 0

    # -------------------------------------------------------------- clutch
    def _capacity(self, u):
        return u["lockup"] * self.lockup_capacity

    def _dtheta(self, x, cap, slip):
        """Rate of the elastic slip angle: the slip, less the plastic flow beyond the capacity."""
        th = x[_THETA]
        if cap <= 0.0:
            return -th / self.PLASTIC_TIME
        excess = self.lockup_stiffness * abs(th) - cap
        if excess <= 0.0:
            return slip
        return slip - math.copysign(excess, th) / (self.lockup_stiffness * self.PLASTIC_TIME)

    def _power_loss(self, x, wp, wt, tp, tt, tc, dtheta):
        return (tp * wp - tt * wt) + tc * (wp - wt) - self.lockup_stiffness * x[_THETA] * dtheta

    def _fluid_held(self, wp, wt):
        """``fluid`` memoised on the last speeds: without shadows the inputs are held over a communication
        step, so the RK4 stages of one step reuse one evaluation (a cache of a pure function: f stays pure)."""
        key = (wp, wt)
        if key != self._fluid_key:
            self._fluid_key, self._fluid_value = key, self.fluid(wp, wt)
        return self._fluid_value

    def begin_step(self, t, h, x, u):
        return self._shadow.begin(h, x, u)

    def discrete_update(self, t, x, u):
        """With the clutch open, a slip angle whose spring torque has relaxed below ``SNAP_TORQUE`` is
        set to 0 and its energy ``k theta^2 / 2`` booked as loss (what the plastic flow would dissipate
        in the end): the relaxation, rate 1 / PLASTIC_TIME, then no longer bounds the sub-step."""
        th = x[_THETA]
        if th != 0.0 and self._capacity(u) <= 0.0 and self.lockup_stiffness * abs(th) < self.SNAP_TORQUE:
            x = list(x)
            x[_THETA], x[_E_LOSS] = 0.0, x[_E_LOSS] + 0.5 * self.lockup_stiffness * th * th
        return x

    def substep_limit(self, t, x, u):
        """RK4's sub-step: ``PLASTIC_TIME`` while the plastic flow may act (the clutch slipping or within
        20 % of its capacity, or open with the spring relaxing); else, with shadows (``components.shadow``),
        ``ACCURACY / rate`` on the stuck clutch's damper against the shadow inertias (rate: the fastest
        eigenvalue of ``theta'' + d M theta' + k M theta = 0``, ``M`` the sum of their ``1 / J``) or on the
        open fluid path's slip (rate ``M |T_p| / |slip|``, the coupling torque being about linear in the
        slip); no limit without shadows (the speeds are held: only the plastic flow is stiff)."""
        wp, wt = self._shadow.speeds(x, u)
        cap, th, slip = self._capacity(u), x[_THETA], wp - wt
        k, d = self.lockup_stiffness, self.lockup_damping
        if (cap <= 0.0 and th != 0.0) or (cap > 0.0 and abs(k * th + d * slip) > 0.8 * cap):
            return self.PLASTIC_TIME
        M = self._shadow.inverse_inertia(u)
        if M == 0.0:
            return math.inf
        if cap > 0.0:
            rate = fastest_eigenvalue(d * M, math.sqrt(k * M))
        else:
            rate = M * abs(self._fluid_held(wp, wt)[0]) / max(abs(slip), 0.05 * abs(wp), 1.0)
        return self.ACCURACY / rate if rate > 0.0 else math.inf

    def f(self, t, x, u):
        wp, wt = self._shadow.speeds(x, u)
        cap = self._capacity(u)
        dtheta = self._dtheta(x, cap, wp - wt)
        tp, tt, _ = self._fluid_held(wp, wt)
        tc, _ = self.clutch_torque(x, cap, wp - wt)
        return [dtheta, self._power_loss(x, wp, wt, tp, tt, tc, dtheta)] + \
            self._shadow.rates(x, u, (tp + tc, tt + tc))

    def clutch_torque(self, x, cap, slip):
        """(torque, state) of the lock-up clutch at capacity ``cap`` and slip ``w_p - w_t``."""
        if cap <= 0.0:
            return 0.0, 0
        tc = self.lockup_stiffness * x[_THETA] + self.lockup_damping * slip
        if tc >= cap:
            return cap, 1
        if tc <= -cap:
            return -cap, 1
        return tc, 2

    def g(self, t, x, u):
        wp, wt = self._shadow.speeds(x, u)
        tp, tt, mode = self.fluid(wp, wt)
        cap = self._capacity(u)
        slip = wp - wt
        tc, state = self.clutch_torque(x, cap, slip)
        dtheta = self._dtheta(x, cap, slip)
        Tp, Tt = tp + tc, tt + tc
        p_in, p_out = Tp * wp, Tt * wt
        return self._shadow.outputs(x, u, (Tp, Tt), {
            "speed_ratio": wt / wp if wp != 0.0 else 0.0,
            "torque_ratio": tt / tp if tp != 0.0 else 1.0,
            "efficiency": p_out / p_in if p_in > 0.0 else 0.0,
            "fluid_pump_torque": tp,
            "fluid_turbine_torque": tt,
            "clutch_torque": tc,
            "slip": slip,
            "power_loss": self._power_loss(x, wp, wt, tp, tt, tc, dtheta),
            "coupling_mode": float(mode),
            "lockup_state": float(state),
            "energy_loss": x[_E_LOSS],
            "potential_energy": 0.5 * self.lockup_stiffness * x[_THETA] * x[_THETA],
        })


class TorqueConverter(_ConverterBase):
    """Hydrodynamic torque converter with a lock-up clutch: Kotwicki's static model, pump and turbine torque as
    quadratic forms in the pump and turbine speeds (Kotwicki, SAE 820393, 1982).

    Eqs. C1-C5 of docs/models/torque_converter.md.

    Speeds in rad/s, torques in N m::

        converter mode (SR < 0.9):  T_p = c1 w_p^2 + c2 w_p w_t + c3 w_t^2
                                    T_t = c4 w_p^2 + c5 w_p w_t + c6 w_t^2
        coupling mode (SR >= 0.9):  T_p = T_t = c7 w_p^2 + c8 w_p w_t + c9 w_t^2

    Defaults: the set of Kotwicki (1982) as quoted by Cho & Hedrick (1989). It
    gives a stall torque ratio 5.7656/3.4325 = 1.68 and c7 + c8 + c9 = -1e-7
    (zero torque at SR = 1). The coupling torque is evaluated in the factorised
    form ``(w_p - w_t)(c7 w_p - c9 w_t)``, i.e. with ``c8 = -(c7 + c9)``
    (32.0085e-3 instead of 32.0084e-3), so that it vanishes exactly at SR = 1
    and joins the reverse-flow branch continuously; ``setup`` refuses
    coefficients with ``|c7 + c8 + c9| > 1e-3 max|c|``. At the switch SR = 0.9 the raw model jumps: pump
    torque 1.7021e-3 -> 1.5955e-3 w_p^2 (-6.3 %), torque ratio 0.966 -> 1
    (+3.5 %). ``blend_width`` (default 0.02) blends the two modes with a
    smoothstep over SR in [0.9 - b/2, 0.9 + b/2] so that the torques are
    continuous (an algebraic jump inside an explicitly coupled loop chatters);
    0 gives the sharp switch. ``coupling_mode`` reports SR >= 0.9.
    ``setup`` checks that coupling torque vanishes at SR = 1 (|c7+c8+c9| small
    against |c7|), that pump torque is positive over SR in [0, 1) and that
    the efficiency SR x TR stays <= 1 in converter mode (ParameterError).
    """

    PARAMETERS = (
        Parameter("c1", 3.4325e-3, "Pump torque coefficient of w_p^2 (converter mode)", q.DIMENSIONLESS, -1.0, 1.0),
        Parameter("c2", 2.2210e-3, "Pump torque coefficient of w_p w_t (converter mode)", q.DIMENSIONLESS, -1.0, 1.0),
        Parameter("c3", -4.6041e-3, "Pump torque coefficient of w_t^2 (converter mode)", q.DIMENSIONLESS, -1.0, 1.0),
        Parameter("c4", 5.7656e-3, "Turbine torque coefficient of w_p^2 (converter mode)", q.DIMENSIONLESS,
                  -1.0, 1.0),
        Parameter("c5", 0.3107e-3, "Turbine torque coefficient of w_p w_t (converter mode)", q.DIMENSIONLESS,
                  -1.0, 1.0),
        Parameter("c6", -5.4323e-3, "Turbine torque coefficient of w_t^2 (converter mode)", q.DIMENSIONLESS,
                  -1.0, 1.0),
        Parameter("c7", -6.7644e-3, "Coupling torque coefficient of w_p^2", q.DIMENSIONLESS, -1.0, 1.0),
        Parameter("c8", 32.0084e-3, "Coupling torque coefficient of w_p w_t", q.DIMENSIONLESS, -1.0, 1.0),
        Parameter("c9", -25.2441e-3, "Coupling torque coefficient of w_t^2", q.DIMENSIONLESS, -1.0, 1.0),
        Parameter("coupling_speed_ratio", 0.9, "Speed ratio of the converter-to-coupling switch", q.DIMENSIONLESS,
                  0.5, 0.99),
        Parameter("blend_width", 0.02, "Width in SR of the smooth blend between the modes (0: sharp switch)",
                  q.DIMENSIONLESS, 0.0, 0.1),
    ) + _ConverterBase.COMMON_PARAMETERS

    def stall_coefficients(self):
        return self.c1, self.c4

    def setup(self):
        name = type(self).__name__
        s = self.coupling_speed_ratio
        if abs(self.c7 + self.c8 + self.c9) > 1e-3 * max(abs(self.c7), abs(self.c8), abs(self.c9)):
            raise ParameterError(name, "c9", self.c9, f"coupling torque must vanish at SR = 1: c7 + c8 + c9 = "
                                 f"{self.c7 + self.c8 + self.c9:.4g}")
        if s + 0.5 * self.blend_width >= 1.0:
            raise ParameterError(name, "blend_width", self.blend_width, "blend reaches past SR = 1")
        self._lo, self._hi = s - 0.5 * self.blend_width, s + 0.5 * self.blend_width
        for k in range(100):
            sr = k / 100.0
            tp = self.c1 + self.c2 * sr + self.c3 * sr * sr
            tt = self.c4 + self.c5 * sr + self.c6 * sr * sr
            if sr <= self._hi and (tp <= 0.0 or sr * tt > tp * (1.0 + 1e-9)):
                raise ParameterError(name, "c1", self.c1, f"converter mode at SR = {sr:g}: pump torque "
                                     f"{tp:.4g} w_p^2, efficiency {sr * tt / tp if tp else math.inf:.3g} "
                                     "(need pump torque > 0 and SR x TR <= 1)")
            tc = self.c7 + self.c8 * sr + self.c9 * sr * sr
            if sr >= self._lo and tc <= 0.0:
                raise ParameterError(name, "c7", self.c7, f"coupling torque {tc:.4g} w_p^2 <= 0 at SR = {sr:g}")
        super().setup()

    def _converter(self, wp, wt):
        return (self.c1 * wp * wp + self.c2 * wp * wt + self.c3 * wt * wt,
                self.c4 * wp * wp + self.c5 * wp * wt + self.c6 * wt * wt)

    def _coupling(self, wp, wt):
        # c7 wp^2 + c8 wp wt + c9 wt^2 with c8 = -(c7 + c9), factorised so that it vanishes exactly at SR = 1.
        return (wp - wt) * (self.c7 * wp - self.c9 * wt)

    def drive(self, wp, wt):
        sr = wt / wp
        mode = 1 if sr >= self.coupling_speed_ratio else 0
        if sr <= self._lo and (sr < self.coupling_speed_ratio):
            tp, tt = self._converter(wp, wt)
            return tp, tt, mode
        if sr >= self._hi:
            tc = self._coupling(wp, wt)
            return tc, tc, mode
        s = (sr - self._lo) / (self._hi - self._lo)
        lam = s * s * (3.0 - 2.0 * s)
        tp, tt = self._converter(wp, wt)
        tc = self._coupling(wp, wt)
        return tp + lam * (tc - tp), tt + lam * (tc - tt), mode


def _k_to_cf(k_rpm):
    """Capacity factor C_f [N m s^2/rad^2] from a K-factor [rpm/sqrt(N m)]: T_p = (N_p/K)^2 = C_f w_p^2."""
    if math.isinf(k_rpm):
        return 0.0
    return (30.0 / (math.pi * k_rpm)) ** 2


DEFAULT_CK_TABLE = ("speed_ratio: 0 0.1 0.2 0.3 0.4 0.5 0.6 0.7 0.8 0.85 0.9 0.95 1; "
                    "torque_ratio: 2 1.8889 1.7778 1.6667 1.5556 1.4444 1.3333 1.2222 1.1111 1.0556 1 1 1; "
                    "k_factor_rpm: 144 144 144.5 145.5 147 149 152 157 166 175 190 240 inf")


class TorqueConverterCK(_ConverterBase):
    """Hydrodynamic torque converter with a lock-up clutch, from capacity-factor and torque-ratio curves over
    the speed ratio.

    Eqs. C6-C7 of docs/models/torque_converter.md.

    ``T_p = C_f(SR) w_p^2``, ``T_t = R_t(SR) T_p``, ``SR = w_t / w_p``, with
    ``C_f`` and ``R_t`` monotone cubic (PCHIP) curves through the table
    ``tables`` (format ``components.maps.parse_curves_text``; rows
    ``speed_ratio:``, ``torque_ratio:`` and either ``k_factor_rpm:`` (the
    K-factor w_p / sqrt(T_p) in rpm/sqrt(N m); ``inf`` for no torque) or
    ``capacity_factor:`` (C_f in N m s^2/rad^2), separated by ``;``). The
    capacity factor is interpolated (not K, which is infinite at SR = 1).

    Defaults: a curve set of the shape of NREL ADVISOR's JDM converter
    (Wipke, Cuddy & Burch 1999) constructed to its three published numbers: stall torque
    ratio 2.0 (linear to 1.0 at SR = 0.9), coupling (R_t = 1) from SR = 0.9,
    K = 144 rpm/sqrt(N m) at stall (192 N m pump torque at a 2000 rpm stall),
    K rising to 190 at SR = 0.9 and infinite at SR = 1. ``setup`` requires the
    speed-ratio axis to run from 0 to 1 (strictly increasing), zero capacity
    at SR = 1 (so that the torque is continuous into reverse flow), capacity
    >= 0, torque ratio > 0 and SR x R_t <= 1 everywhere (checked on the
    interpolated curve); otherwise ParameterError.
    """

    PARAMETERS = (
        Parameter("tables", DEFAULT_CK_TABLE, "Capacity factor / torque ratio tables over speed ratio (text)", None),
    ) + _ConverterBase.COMMON_PARAMETERS

    def stall_coefficients(self):
        return self._cf(0.0), self._cf(0.0) * self._tr(0.0)

    def setup(self):
        name = type(self).__name__
        try:
            rows = maps.parse_curves_text(self.tables, ("speed_ratio", "torque_ratio", "k_factor_rpm",
                                                        "capacity_factor"))
            missing = [k for k in ("speed_ratio", "torque_ratio") if k not in rows]
            if missing or ("k_factor_rpm" in rows) == ("capacity_factor" in rows):
                raise maps.TableError("needs rows speed_ratio, torque_ratio and one of k_factor_rpm, capacity_factor")
            sr = rows["speed_ratio"]
            maps.check_axis(sr, "speed_ratio")
            if sr[0] != 0.0 or sr[-1] != 1.0:
                raise maps.TableError(f"speed_ratio must run from 0 to 1, runs from {sr[0]:g} to {sr[-1]:g}")
            if "k_factor_rpm" in rows:
                if any(not k > 0.0 for k in rows["k_factor_rpm"]):
                    raise maps.TableError("k_factor_rpm must be > 0")
                cf = [_k_to_cf(k) for k in rows["k_factor_rpm"]]
            else:
                cf = rows["capacity_factor"]
            tr = rows["torque_ratio"]
            if any(c < 0.0 for c in cf):
                raise maps.TableError("capacity factor must be >= 0")
            if cf[-1] != 0.0:
                raise maps.TableError(f"capacity at SR = 1 must be 0 (k_factor_rpm inf), is {cf[-1]:g}")
            if any(not r > 0.0 for r in tr):
                raise maps.TableError("torque_ratio must be > 0")
            self._cf = maps.Curve(sr, cf, "capacity_factor")
            self._tr = maps.Curve(sr, tr, "torque_ratio")
        except maps.TableError as exc:
            raise ParameterError(name, "tables", self.tables[:60], str(exc)) from None
        for k in range(1001):
            s = k / 1000.0
            if s * self._tr(s) > 1.0 + 1e-9:
                raise ParameterError(name, "tables", self.tables[:60],
                                     f"efficiency SR x TR = {s * self._tr(s):.4g} > 1 at SR = {s:g}")
            if self._cf(s) < 0.0:
                raise ParameterError(name, "tables", self.tables[:60], f"capacity < 0 at SR = {s:g}")
        self._coupling_sr = next((s for s, r in zip(sr, tr) if r <= 1.0), 1.0)
        super().setup()

    def capacity_factor(self, sr):
        return self._cf(sr)

    def torque_ratio(self, sr):
        return self._tr(sr)

    def drive(self, wp, wt):
        sr = wt / wp
        tp = self._cf(sr) * wp * wp
        return tp, self._tr(sr) * tp, (1 if sr >= self._coupling_sr else 0)


#: state indices, from the order of the converters' ``STATES`` (never typed by hand)
_THETA, _E_LOSS = state_indices(_ConverterBase.STATES, "lockup_slip_angle", "E_loss")
