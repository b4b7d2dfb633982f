"""Spark-ignition engines for the powertrain: a two-state mean-value model and a one-state map model.

Both have the port ``crankshaft`` (flow out, outputs the speed ``crankshaft.w``,
takes the load torque ``crankshaft.tau``, e.g. the converter's pump torque)
and the input ``throttle`` [deg, 0..90], and an idle-speed controller so that
they idle instead of stalling at zero throttle.

Neither models a starter or a stall: combustion is modelled down to zero
speed (the engine would restart on its own), so start a run at or above
idle speed (the default initial speed is ``idle_speed``). An engine driven
backwards faster than ``w_reverse_limit`` is reported as an error (the FMU
step is discarded and undone).
"""
from __future__ import annotations

import math

from . import maps
from . import quantities as q
from .declare import Component, Input, Output, Parameter, ParameterError, RotationalPort, State

RPM = math.pi / 30.0          # rad/s per rpm
R_GAS = 8.314                 # J/(mol K), MODELS.md 4.1
M_AIR = 28.964e-3             # kg/mol (28.964 kg/kmol), MODELS.md 4.1
N_DELAY = 4                   # stages of the intake-to-torque delay (Erlang chain in crank angle)
REV_BAND = 200.0 * RPM        # rev limiter fade-out band


def throttle_characteristic(alpha_deg: float) -> float:
    """TC(alpha) = 1 - cos(1.14459 alpha - 1.06) for alpha <= 79.46 deg, else 1 (seed 001 eq. "TC", MODELS.md 4.1).

    The cosine's argument is in degrees: TC(0) = 1.7e-4, TC(79.46) = 0.998.
    """
    if alpha_deg >= 79.46:
        return 1.0
    return 1.0 - math.cos(math.radians(1.14459 * alpha_deg - 1.06))


def pressure_ratio_influence(p_ratio: float) -> float:
    """PRI(p) = 1 - exp(9 (p - 1)), p = P_m / P_atm (seed 001 eq. "PRI", MODELS.md 4.1); < 0 means back-flow."""
    return 1.0 - math.exp(9.0 * (p_ratio - 1.0))


#: Width (in valve fraction) over which the idle controllers' conditional integration fades out
#: at a limit. A hard switch (dz = 0 beyond the limit, else e) makes the integral slide along the
#: limit in a chattering mode that fixed-step RK4 tolerates but a stiff variable-step solver (the
#: monolithic reference) cannot pass; a linear fade over 2 % of the range is continuous, and its
#: slope e k_i / band (<= ~100 1/s) is far from stiff.
ANTI_WINDUP_BAND = 0.02

#: Start band of the mean-value engine's idle governor: a ``w_start`` up to this far above
#: ``idle_speed`` counts as idling (the idle valve holds it: no-load equilibrium start), one further
#: above as running at speed on the throttle (governor inactive, integrator parked; see
#: ``MeanValueEngine.initial_state``). A stated choice: the scenarios start either at idle or
#: 590+ rpm above it; 100 rpm is well clear of both.
IDLE_START_BAND = 100.0 * math.pi / 30.0


def _windup_factor(v: float, lo: float, hi: float, e: float, band: float) -> float:
    """Conditional integration, continuous: 1 inside [lo, hi], fading to 0 over ``band`` beyond the
    limit that the error ``e`` pushes towards (lo for e < 0, hi for e > 0)."""
    if e > 0.0:
        s = (hi + band - v) / band
    else:
        s = (v - (lo - band)) / band
    return 1.0 if s >= 1.0 else (0.0 if s <= 0.0 else s)


def _smooth_sign(w: float, w_s: float) -> float:
    """w / sqrt(w^2 + w_s^2): the sign of w, regularised so that a friction torque vanishes at standstill."""
    return w / math.sqrt(w * w + w_s * w_s)


class MeanValueEngine(Component):
    """Two-state mean-value SI engine (Cho & Hedrick 1989 as given in seed 001, MODELS.md 4.1).

    States: manifold pressure ``P_m`` and engine speed ``w_e``, plus the
    intake-to-torque delay stages, the idle controller's integral and the
    fuel used.

    Manifold (seed 001 "State equations", MODELS.md 4.1)::

        dP_m/dt = R T_m / (M_air V_m) (mdot_ai + mdot_Vm - mdot_ao)
        mdot_ai = MAX TC(alpha) PRI(P_m/P_atm) + mdot_idle      (+ the idle bypass, below)
        mdot_ao = c_1 eta_vol m_air w_e,  c_1 = V_e / (4 pi V_m),  m_air = P_m V_m M_air / (R T_m)
        eta_vol = (24.5 w_e - 3.10e4) m_air^2 + (-0.167 w_e + 222) m_air + (8.10e-4 w_e + 0.352)

    Crankshaft: ``J_e dw_e/dt = T_i - T_f - T_p - T_load``.

    **Indicated torque and the reading of c_T.** The seed prints
    ``T_i(t) = c_T mdot_ao(t - dt_it) / w_e`` with c_T = 498636. Read
    literally that gives about 150 N m at wide-open throttle (indicated
    efficiency about 0.17: too low for a 3.8 L V6 rated above 300 N m).
    The physical reading (MODELS.md 4.1), used here, is
    ``T_i = c_T m_a(t - dt_it)`` with ``m_a`` the air mass per cylinder
    charge, ``m_a = 4 pi mdot_ao / (n_cyl w_e) = V_e eta_vol m_air / (n_cyl V_m)``
    (no division by w_e: it is defined at standstill): about 318 N m at
    wide-open throttle, indicated efficiency about 0.35 (c_T [N m/kg] times
    4 pi / n_cyl is the indicated work per kg of air, 1.04 MJ/kg; times AFR
    14.7 over 44 MJ/kg fuel). ``tests/test_engine.py`` evaluates both readings.
    Steady wide-open throttle with the defaults (held speed; ``T_m`` = 293 K,
    which the seed does not give):

        speed [rpm]           1000  2000  3000  4000  5000  6000
        P_m / P_atm           0.98  0.95  0.92  0.87  0.80  0.71   (MAX = 0.1843 kg/s limits the flow)
        indicated T_i [N m]    298   310   316   316   306   283   (literal reading: x 6/(4 pi) = 0.477)
        brake T_b [N m]        261   263   256   240   209   163
        brake power [kW]        27    55    81   100   109   102

    **Intake-to-torque delay** ``dt_it = 5.48 / w_e`` (seed 001; 5.48 rad =
    314 crank degrees). It is a constant delay in crank angle, so it is kept
    as a chain of ``N_DELAY`` = 4 first-order stages in crank angle:
    ``dq_k/dt = (N w_e / 5.48) (q_{k-1} - q_k)``, ``q_0 = m_a``,
    ``T_i = c_T q_N``. Its mean delay (the centroid of the impulse response)
    is exactly 5.48 / w_e at constant speed, it never undershoots (a Pade
    approximation would), and it is an ordinary ODE state (no history
    buffer, no globals). Below ``w_delay_min`` the stage rate is held, so the
    delay is at most 5.48 / w_delay_min.

    **Friction and pumping** (not given in the seed): friction mean effective
    pressure after Barnes-Moss, Heywood, *Internal Combustion Engine
    Fundamentals* (1988), eq. 13.20:
    ``FMEP = a + b (N/1000 rpm) + c (N/1000 rpm)^2`` with a = 0.97 bar,
    b = 0.15 bar, c = 0.05 bar; ``T_f = FMEP V_e / (4 pi)``. Pumping torque
    ``T_p = (P_exh - P_m) V_e / (4 pi)`` (the gas-exchange loop of a
    four-stroke, MODELS.md 4.1). Both are multiplied by the regularised sign
    ``w/sqrt(w^2 + w_s^2)`` so that they vanish at standstill.

    **Fuel**: ``mdot_fuel = mdot_ao / AFR`` (stoichiometric 14.7 by default);
    the integral ``fuel_mass`` is a state.

    **Rev limiter** (not in the seed): above ``rev_limit`` (6500 rpm) the
    indicated torque and the fuel fade out linearly over 200 rpm (fuel cut).

    **Idle-speed control** (not in the seed): an idle air bypass valve in
    parallel with the throttle, ``mdot_idle = idle_air_max u PRI``, with a PID
    controller on speed ``u = clamp(k_p (w_idle - w_e) + k_i z - k_d dw_e/dt, 0, 1)``,
    ``dz/dt = w_idle - w_e`` (conditional integration: frozen while ``u``
    saturates in the direction of the error, so it does not wind up while
    driving above idle). The D part uses the crank acceleration from the
    torque balance (so ``idle_valve`` and ``air_mass_flow_in`` feed through
    from ``crankshaft.tau``; the speed output does not): the engine's own
    speed-manifold mode at idle is lightly damped (linearised poles
    -2.1 +- 4.8j rad/s), and a PI alone leaves the idle hunting; with the
    defaults the closed-loop poles are about -1.5, -4.6, -9.5 +- 11.5j.

    **Initial state** (``initial_state``): speed ``w_start``, the manifold at
    its no-load equilibrium pressure for that speed (brake torque 0) and the
    delay stages at its charge. The idle integral depends on where
    ``w_start`` lies:

    * at or below ``idle_speed + IDLE_START_BAND`` (100 rpm; the default
      ``w_start`` is ``idle_speed``): the engine idles, the idle valve
      holds ``w_start`` at no load (the integral that makes bypass flow =
      cylinder flow). At ``w_start = idle_speed`` this is the governor's own
      equilibrium (every derivative is zero);
    * further above: the engine runs at speed on the throttle, where the
      idle governor is not active: its valve is shut and its conditional
      integration has *parked* the integrator, at
      ``z = min(z_idle, z_shut(w_start))``. ``z_idle`` holds idle at no
      load (the learned idle air flow, which the governor needs again
      when the speed returns to idle; a zero integral would make every
      return to idle undershoot by the whole idle opening); ``z_shut(w) =
      (k_p (w - w_idle) - ANTI_WINDUP_BAND) / k_i`` is where the integrator
      stops winding down at speed ``w`` (valve command at the edge of the
      anti-windup fade). ``z_idle`` applies from ``w_idle + (u_idle +
      ANTI_WINDUP_BAND)/k_p`` upward (u_idle = 0.357 with the defaults:
      from 1470 rpm); below, down to 850 rpm, the valve is just shut. The
      valve is closed from t = 0 and the integral frozen (as long as the D
      part on the crank acceleration does not reopen it), so the brake
      torque of an engine held at speed does not drift. (Before issue 7 the
      no-load hold applied at every ``w_start``: above idle that is no
      equilibrium of the governor, dz/dt = w_idle - w_start, and the valve
      took ~1 s to close, the torque drifting by tens of N m; scenarios set
      ``start: {idle_integral: 0}`` to avoid it.)

    Vacuum booster: the optional input ``vacuum_booster_flow`` is mdot_Vm.

    **Energies** (states ``E_indicated``, ``E_friction``; outputs ``indicated_work``,
    ``friction_work``, ``kinetic_energy``): from the crankshaft equation, exactly
    ``integral(T_i w) = delta(J_e w^2/2) + integral((T_f + T_p) w) + integral(T_load w)``:
    the indicated work is what the engine puts into the driveline account
    (``cosim.energy``); the fuel's chemical energy (``fuel_mass_used`` x LHV) minus it is the
    heat the mean-value model does not resolve.
    """

    #: Largest RK4 sub-step (issue 7): the stiffest eigenvalue along a WOT launch is ~400 1/s (manifold
    #: near WOT and the delay stages, 4 w/5.48 up to ~500 1/s at the rev limit): lambda h <= 1 at 2 ms.
    #: A longer ``integrator_step`` is bounded by ``substep_limit``.
    MAX_SUBSTEP = 2e-3
    #: The stiffest eigenvalue over the delay stages' rate ``N_DELAY w / delay_angle``: at most 1.55
    #: (80 rad/s; 1.18 at 400-600 rad/s, the manifold's share shrinking), from the numerical Jacobian
    #: at 80-600 rad/s and throttle 0-90 deg (the load held).
    STIFFNESS_OVER_DELAY_RATE = 1.6
    DEFAULT_EXPERIMENT = {"start_time": 0.0, "stop_time": 2.0, "step_size": 1e-3}

    PORTS = (RotationalPort("crankshaft", "out", "w", "engine output shaft", shadow=True),)
    INPUTS = (
        Input("throttle", q.THROTTLE_ANGLE, "Throttle plate angle (0 closed, 90 wide open)", 0.0, 0.0, 90.0),
        Input("vacuum_booster_flow", q.MASS_FLOW_RATE, "Air flow from the brake vacuum booster into the manifold",
              0.0, 0.0, 0.05),
    )
    PARAMETERS = (
        Parameter("J_e", 0.18, "Effective engine inertia (crank, flywheel, converter pump)", q.INERTIA, 0.01, 5.0),
        Parameter("V_e", 0.0038, "Engine displacement", q.VOLUME, 1e-4, 0.02),
        Parameter("V_m", 0.0027, "Intake manifold volume", q.VOLUME, 1e-4, 0.05),
        Parameter("n_cyl", 6, "Number of cylinders (defines the charge per cylinder in T_i = c_T m_a)",
                  None, 1, 16),
        Parameter("T_m", 293.15, "Manifold air temperature (constant)", q.TEMPERATURE, 200.0, 400.0),
        Parameter("P_atm", 101325.0, "Ambient pressure", q.PRESSURE, 5e4, 1.2e5, tunable=True),
        Parameter("P_exh", 105000.0, "Exhaust back pressure (pumping torque)", q.PRESSURE, 5e4, 2e5, tunable=True),
        Parameter("MAX", 0.1843, "Maximum throttle air flow (seed 001)", q.MASS_FLOW_RATE, 1e-3, 2.0),
        Parameter("c_T", 498636.0, "Torque constant: indicated torque per kg of air per cylinder charge",
                  q.DIMENSIONLESS, 1e4, 1e7),
        Parameter("delay_angle", 5.48, "Intake-to-torque delay in crank angle (seed: dt_it = 5.48 / w_e)",
                  q.ANGLE, 0.1, 20.0),
        Parameter("w_delay_min", 10.0, "Speed below which the delay stage rate is held", q.ANGULAR_VELOCITY,
                  0.1, 200.0),
        Parameter("fmep_a", 0.97e5, "Friction MEP constant term (Heywood 1988 eq. 13.20)", q.PRESSURE, 0.0, 1e6),
        Parameter("fmep_b", 0.15e5, "Friction MEP coefficient of N/(1000 rpm)", q.PRESSURE, 0.0, 1e6),
        Parameter("fmep_c", 0.05e5, "Friction MEP coefficient of (N/(1000 rpm))^2", q.PRESSURE, 0.0, 1e6),
        Parameter("w_smooth", 1.0, "Speed scale of the regularised sign of friction and pumping",
                  q.ANGULAR_VELOCITY, 1e-3, 50.0),
        Parameter("AFR", 14.7, "Air-fuel ratio (stoichiometric gasoline 14.7)", q.DIMENSIONLESS, 5.0, 40.0,
                  tunable=True),
        Parameter("idle_speed", 750.0 * RPM, "Idle speed target", q.ANGULAR_VELOCITY, 20.0, 300.0, tunable=True),
        Parameter("idle_air_max", 0.012, "Idle bypass air flow at full valve opening (choked)", q.MASS_FLOW_RATE,
                  0.0, 0.2, tunable=True),
        Parameter("idle_kp", 0.005, "Idle PID proportional gain [valve fraction per rad/s]", q.DIMENSIONLESS,
                  0.0, 10.0, tunable=True),
        Parameter("idle_ki", 0.01, "Idle PID integral gain [valve fraction per rad]", q.DIMENSIONLESS,
                  0.0, 100.0, tunable=True),
        Parameter("idle_kd", 0.0015, "Idle PID derivative gain on the crank acceleration [valve fraction per rad/s2]",
                  q.DIMENSIONLESS, 0.0, 10.0, tunable=True),
        Parameter("w_start", 750.0 * RPM, "Initial engine speed (the manifold starts at its no-load equilibrium)",
                  q.ANGULAR_VELOCITY, 0.0, 800.0),
        Parameter("w_reverse_limit", 10.0, "Backward speed beyond which the engine reports an error",
                  q.ANGULAR_VELOCITY, 0.0, 1000.0),
        Parameter("rev_limit", 6500.0 * RPM, "Rev limiter: combustion fades out linearly over the next 200 rpm",
                  q.ANGULAR_VELOCITY, 100.0, 2000.0, tunable=True),
    )
    STATES = (
        State("P_m", q.PRESSURE, "Intake manifold pressure", 101325.0, limit=1e7),
        State("w_e", q.ANGULAR_VELOCITY, "Engine speed", 750.0 * RPM, limit=2000.0),
        State("charge_1", q.MASS, "Intake-to-torque delay stage 1 (air per cylinder charge)", 0.0, limit=1.0),
        State("charge_2", q.MASS, "Intake-to-torque delay stage 2", 0.0, limit=1.0),
        State("charge_3", q.MASS, "Intake-to-torque delay stage 3", 0.0, limit=1.0),
        State("charge_4", q.MASS, "Intake-to-torque delay stage 4 (the charge that burns)", 0.0, limit=1.0),
        State("idle_integral", q.ANGLE, "Integral of the idle speed error", 0.0, limit=1e6),
        State("fuel_mass", q.MASS, "Fuel used since the start", 0.0),
        State("E_indicated", q.ENERGY, "Indicated work since the start, integral of T_i w_e", 0.0, 1e15),
        State("E_friction", q.ENERGY, "Friction and pumping work since the start, integral of (T_f + T_p) w_e",
              0.0, 1e15),
    )
    OUTPUTS = (
        Output("manifold_pressure", q.PRESSURE, "Intake manifold pressure P_m"),
        Output("indicated_torque", q.TORQUE, "Indicated (gross combustion) torque T_i"),
        Output("friction_torque", q.TORQUE, "Friction torque T_f"),
        Output("pumping_torque", q.TORQUE, "Pumping torque T_p"),
        Output("brake_torque", q.TORQUE, "Brake torque at the crankshaft T_i - T_f - T_p"),
        Output("brake_power", q.POWER, "Brake power (brake torque x speed)"),
        Output("air_mass_flow_in", q.MASS_FLOW_RATE, "Air flow into the manifold (throttle + idle bypass)",
               depends_on=("crankshaft.tau", "throttle")),
        Output("air_mass_flow_out", q.MASS_FLOW_RATE, "Air flow into the cylinders mdot_ao"),
        Output("fuel_mass_flow", q.MASS_FLOW_RATE, "Fuel flow mdot_ao / AFR"),
        Output("fuel_mass_used", q.MASS, "Fuel used since the start"),
        Output("volumetric_efficiency", q.DIMENSIONLESS, "Volumetric efficiency eta_vol"),
        Output("idle_valve", q.DIMENSIONLESS, "Idle bypass valve opening 0..1", depends_on=("crankshaft.tau",)),
        Output("speed_rpm", q.DIMENSIONLESS, "Engine speed in rpm (for plots)"),
        Output("indicated_work", q.ENERGY, "Indicated work since the start (the energy combustion delivers)"),
        Output("friction_work", q.ENERGY, "Friction and pumping work since the start (engine losses)"),
        Output("kinetic_energy", q.ENERGY, "Kinetic energy of the crank train J_e w_e^2/2"),
    )

    def setup(self):
        self._k_m = self.V_m * M_AIR / (R_GAS * self.T_m)        # m_air = k_m P_m
        self._k_p = R_GAS * self.T_m / (M_AIR * self.V_m)        # dP_m/dt = k_p (sum of flows)
        self._c1 = self.V_e / (4.0 * math.pi * self.V_m)
        self._charge = self.V_e / (self.n_cyl * self.V_m)        # m_a = charge * eta_vol * m_air
        self._mep_to_torque = self.V_e / (4.0 * math.pi)
        self._stage_rate = N_DELAY / self.delay_angle            # per rad of crank angle
        if self.P_exh < 0.5 * self.P_atm:
            raise ParameterError(type(self).__name__, "P_exh", self.P_exh, "below half the ambient pressure")

    # ------------------------------------------------------------------ sub-models
    def eta_vol(self, w, m_air):
        """Volumetric efficiency (seed 001 eq. "eta_vol", MODELS.md 4.1), kept >= 0."""
        eta = (24.5 * w - 3.10e4) * m_air * m_air + (-0.167 * w + 222.0) * m_air + (8.10e-4 * w + 0.352)
        return eta if eta > 0.0 else 0.0

    def friction_torque(self, w):
        n = abs(w) / (1000.0 * RPM)
        return (self.fmep_a + self.fmep_b * n + self.fmep_c * n * n) * self._mep_to_torque \
            * _smooth_sign(w, self.w_smooth)

    def pumping_torque(self, w, P_m):
        return (self.P_exh - P_m) * self._mep_to_torque * _smooth_sign(w, self.w_smooth)

    def combustion_factor(self, w):
        """Rev limiter (fuel cut): 1 below ``rev_limit``, linear to 0 over the next 200 rpm."""
        r = (self.rev_limit + REV_BAND - w) / REV_BAND
        return 1.0 if r >= 1.0 else (0.0 if r <= 0.0 else r)

    def indicated_torque(self, x):
        return self.c_T * x[5] * self.combustion_factor(x[1])

    def _idle_command(self, x, u, brake=None):
        """Unsaturated idle valve command: PID on speed, the D part on the crank acceleration (``brake``:
        the brake torque ``T_i - T_f - T_p`` at ``x`` if the caller has it)."""
        w = x[1]
        if brake is None:
            brake = self.indicated_torque(x) - self.friction_torque(w) - self.pumping_torque(w, x[0])
        accel = (brake - u["crankshaft.tau"]) / self.J_e
        return self.idle_kp * (self.idle_speed - w) + self.idle_ki * x[6] - self.idle_kd * accel

    @staticmethod
    def _valve(command):
        return 0.0 if command < 0.0 else (1.0 if command > 1.0 else command)

    def _flows(self, x, u, valve):
        """Air flows at the idle valve opening ``valve``: (m_dot_ai, m_dot_ao, m_air, eta, valve)."""
        P_m, w = x[0], x[1]
        pri = pressure_ratio_influence(P_m / self.P_atm)
        m_dot_ai = (self.MAX * throttle_characteristic(u["throttle"]) + self.idle_air_max * valve) * pri
        m_air = self._k_m * P_m
        eta = self.eta_vol(w, m_air)
        m_dot_ao = self._c1 * eta * m_air * (w if w > 0.0 else 0.0)
        return m_dot_ai, m_dot_ao, m_air, eta, valve

    def charge(self, P_m, w):
        """Air mass per cylinder charge m_a = 4 pi mdot_ao / (n_cyl w_e) (defined at w_e = 0)."""
        m_air = self._k_m * P_m
        return self._charge * self.eta_vol(w, m_air) * m_air

    # ------------------------------------------------------------------ Component API
    def holding_integral(self, w):
        """Idle integral with which the idle valve alone (closed throttle) holds speed ``w`` at no load,
        with the manifold at its no-load equilibrium (0 when the governor cannot: no valve, no I part)."""
        P_m = self.equilibrium_pressure(w)
        m_dot_ao = self._c1 * self.eta_vol(w, self._k_m * P_m) * self._k_m * P_m * w
        pri = pressure_ratio_influence(P_m / self.P_atm)
        if not (self.idle_ki > 0.0 and self.idle_air_max > 0.0 and pri > 0.0):
            return 0.0
        need = (m_dot_ao / pri - self.MAX * throttle_characteristic(0.0)) / self.idle_air_max
        need = min(max(need, 0.0), 1.0)
        return max(0.0, (need - self.idle_kp * (self.idle_speed - w)) / self.idle_ki)

    def initial_integral(self, w):
        """Idle integral at the start (class docstring, "Initial state"): the no-load hold near idle,
        the parked integrator ``min(z_idle, z_shut(w))`` above ``idle_speed + IDLE_START_BAND``."""
        if w <= self.idle_speed + IDLE_START_BAND or self.idle_ki <= 0.0:
            return self.holding_integral(w)
        z_shut = (self.idle_kp * (w - self.idle_speed) - ANTI_WINDUP_BAND) / self.idle_ki
        return min(self.holding_integral(self.idle_speed), z_shut)

    def initial_state(self):
        w = self.w_start
        P_m = self.equilibrium_pressure(w)
        qa = self.charge(P_m, w)
        return [P_m, w, qa, qa, qa, qa, self.initial_integral(w), 0.0, 0.0, 0.0]

    def equilibrium_pressure(self, w, load=0.0):
        """Manifold pressure at which brake torque = ``load`` at speed ``w`` (bisection; clamped to [0.02, 1] P_atm)."""
        lo, hi = 0.02 * self.P_atm, self.P_atm

        def net(P):
            return self.c_T * self.charge(P, w) - self.friction_torque(w) - self.pumping_torque(w, P) - load
        if net(lo) >= 0.0:
            return lo
        if net(hi) <= 0.0:
            return hi
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if net(mid) > 0.0:
                hi = mid
            else:
                lo = mid
        return 0.5 * (lo + hi)

    def substep_limit(self, t, x, u) -> float:
        """Largest RK4 sub-step: lambda h <= 2 on the stiffest eigenvalue, ``STIFFNESS_OVER_DELAY_RATE``
        times the delay stages' rate at the current speed (RK4's real-axis limit is 2.78)."""
        w = x[1] if x[1] > self.w_delay_min else self.w_delay_min
        return 2.0 / (self.STIFFNESS_OVER_DELAY_RATE * self._stage_rate * w)

    def f(self, t, x, u):
        P_m, w = x[0], x[1]
        T_i = self.indicated_torque(x)
        T_fp = self.friction_torque(w) + self.pumping_torque(w, P_m)
        command = self._idle_command(x, u, T_i - T_fp)
        m_dot_ai, m_dot_ao, m_air, eta, _ = self._flows(x, u, self._valve(command))
        dP = self._k_p * (m_dot_ai + u["vacuum_booster_flow"] - m_dot_ao)
        dw = (T_i - T_fp - u["crankshaft.tau"]) / self.J_e
        rate = self._stage_rate * (w if w > self.w_delay_min else self.w_delay_min)
        q_in = self._charge * eta * m_air
        d1 = rate * (q_in - x[2])
        d2 = rate * (x[2] - x[3])
        d3 = rate * (x[3] - x[4])
        d4 = rate * (x[4] - x[5])
        e = self.idle_speed - w
        dz = e * _windup_factor(command, 0.0, 1.0, e, ANTI_WINDUP_BAND)
        return [dP, dw, d1, d2, d3, d4, dz, m_dot_ao * self.combustion_factor(w) / self.AFR, T_i * w, T_fp * w]

    def g(self, t, x, u):
        P_m, w = x[0], x[1]
        if w < -self.w_reverse_limit:
            raise ValueError(f"engine driven backwards: w_e = {w:.4g} rad/s < -{self.w_reverse_limit:g} rad/s "
                             f"(crankshaft.tau = {u['crankshaft.tau']:.4g} N.m)")
        T_i = self.indicated_torque(x)
        T_f = self.friction_torque(w)
        T_p = self.pumping_torque(w, P_m)
        T_b = T_i - T_f - T_p
        m_dot_ai, m_dot_ao, m_air, eta, valve = self._flows(x, u, self._valve(self._idle_command(x, u, T_b)))
        return {
            "crankshaft.w": w, "crankshaft.J": self.J_e, "crankshaft.a": T_b / self.J_e,
            "manifold_pressure": P_m,
            "indicated_torque": T_i,
            "friction_torque": T_f,
            "pumping_torque": T_p,
            "brake_torque": T_b,
            "brake_power": T_b * w,
            "air_mass_flow_in": m_dot_ai,
            "air_mass_flow_out": m_dot_ao,
            "fuel_mass_flow": m_dot_ao * self.combustion_factor(w) / self.AFR,
            "fuel_mass_used": x[7],
            "volumetric_efficiency": eta,
            "idle_valve": valve,
            "speed_rpm": w / RPM,
            "indicated_work": x[8],
            "friction_work": x[9],
            "kinetic_energy": 0.5 * self.J_e * w * w,
        }


# ============================================================================ map engine
#: Axes of the default map (MODELS.md 4.2: 1000..6000 rpm, 0..90 deg).
DEFAULT_SPEEDS_RPM = (1000, 1500, 2000, 2500, 3000, 3500, 4000, 4500, 5000, 5500, 6000)
DEFAULT_THROTTLES = (0, 2.5, 5, 7.5, 10, 12.5, 15, 20, 25, 30, 40, 50, 60, 75, 90)


def default_torque_map():
    """The default net (shaft) torque map [N m], rows by throttle, columns by speed.

    Constructed to the shape of seed 001's "Engine model using Engine Map"
    figure (a 3.8 L class engine): closed-throttle drag from -25 N m at
    1000 rpm to -80 N m at 6000 rpm, wide-open throttle 280 N m at 3200 rpm
    falling to about 240 / 215 N m at 1000 / 6000 rpm, and a throttle
    response that saturates earlier at low speed (the seed's curves bunch
    between 15 and 25 deg)::

        T_ct(n) = -(14 + 11 n),   T_wot(n) = 280 - 8 (n - 3.2)^2,   n = N / 1000 rpm
        T = T_ct + (T_wot - T_ct) (1 - exp(-alpha/a_c)) / (1 - exp(-90/a_c)),  a_c = 4 + 3.2 n  [deg]
    """
    rows = []
    for a in DEFAULT_THROTTLES:
        row = []
        for N in DEFAULT_SPEEDS_RPM:
            n = N / 1000.0
            t_ct = -(14.0 + 11.0 * n)
            t_wot = 280.0 - 8.0 * (n - 3.2) ** 2
            a_c = 4.0 + 3.2 * n
            frac = (1.0 - math.exp(-a / a_c)) / (1.0 - math.exp(-90.0 / a_c))
            row.append(round(t_ct + (t_wot - t_ct) * frac, 3))
        rows.append(row)
    return rows


def default_fuel_map(torque_rows):
    """Default fuel rate map [g/s] consistent with the default torque map.

    Indicated torque = net torque + the closed-throttle drag (friction and
    pumping); fuel = indicated power / (eta_i LHV) with eta_i = 0.36,
    LHV = 43 MJ/kg. Zero at closed throttle (deceleration fuel cut-off).
    """
    rows = []
    for j, a in enumerate(DEFAULT_THROTTLES):
        row = []
        for i, N in enumerate(DEFAULT_SPEEDS_RPM):
            t_ind = torque_rows[j][i] - torque_rows[0][i]
            row.append(round(1000.0 * max(t_ind, 0.0) * N * RPM / (0.36 * 43e6), 4))
        rows.append(row)
    return rows


DEFAULT_TORQUE_MAP = maps.format_map_text(DEFAULT_SPEEDS_RPM, DEFAULT_THROTTLES, default_torque_map())
DEFAULT_FUEL_MAP = maps.format_map_text(DEFAULT_SPEEDS_RPM, DEFAULT_THROTTLES,
                                        default_fuel_map(default_torque_map()), unit="g/s")


class MapEngine(Component):
    """One-state map engine (seed 001 "Engine model using Engine Map", MODELS.md 4.2).

    ``J_e dw_e/dt = T_net(w_e, alpha_eff) - T_load`` with ``T_net`` a 2-D
    table over engine speed and throttle angle, interpolated by a C1 monotone
    bicubic Hermite patch (``components.maps.Map2D``; reproduces the table at
    its nodes, no overshoot along either axis), arguments clamped to the
    map's axes (below its lowest speed the lowest speed's torque is used).

    Maps: ``torque_map`` holds a map as text (format in ``components.maps``:
    ``speed_rpm: 1000 2000 ...; throttle 0: -20 -35 ...; throttle 90: ...``,
    rows separated by ``;`` or newlines; values in N m); ``torque_map_file``,
    if not empty, names a file in the same format and takes precedence. A
    relative path is looked up in the working directory, then in the
    directory holding the ``components`` package (an FMU's ``resources/``
    folder, the project root in a checkout), then in ``components/data/``.
    ``fuel_map`` / ``fuel_map_file``: optional fuel map on the same kind of
    axes, values in g/s or kg/s (``unit: g/s`` row) of fuel rate, or in
    g/kWh of BSFC (``unit: g/kWh``; fuel = BSFC x brake power, zero when
    the torque is negative); ``fuel_map = "none"`` switches fuel off. The
    defaults are ``DEFAULT_TORQUE_MAP`` / ``DEFAULT_FUEL_MAP`` (see
    ``default_torque_map``). A map whose axes are not strictly increasing,
    whose rows have the wrong length or that holds a non-finite value gives a
    ``ParameterError``.

    Idle governor: ``alpha_eff = min(90, alpha + alpha_idle)`` with a PI on
    speed, ``alpha_idle = clamp(k_p (w_idle - w_e) + k_i z, 0, idle_throttle_max)``
    (conditional integration against wind-up). A negative (drag) torque is
    multiplied by the regularised sign ``w/sqrt(w^2 + w_s^2)`` so that it
    vanishes at standstill. Rev limiter: above ``rev_limit`` a positive
    torque fades linearly (over 200 rpm) into the closed-throttle drag, and
    the fuel to 0.

    **Energies** (state ``E_brake``; outputs ``brake_work``, ``kinetic_energy``): exactly
    ``integral(T_net w) = delta(J_e w^2/2) + integral(T_load w)``; the map's net torque already
    contains friction and pumping, so ``brake_work`` is the engine's input to the driveline
    account (``cosim.energy``; negative while the closed-throttle drag brakes the car).
    """

    #: Largest RK4 sub-step (issue 7): the stiffest eigenvalue along a WOT launch is ~400 1/s (manifold
    #: near WOT and the delay stages, 4 w/5.48 up to ~500 1/s at the rev limit): lambda h <= 1 at 2 ms.
    MAX_SUBSTEP = 2e-3
    DEFAULT_EXPERIMENT = {"start_time": 0.0, "stop_time": 2.0, "step_size": 1e-3}

    PORTS = (RotationalPort("crankshaft", "out", "w", "engine output shaft", shadow=True),)
    INPUTS = (Input("throttle", q.THROTTLE_ANGLE, "Throttle angle (0 closed, 90 wide open)", 0.0, 0.0, 90.0),)
    PARAMETERS = (
        Parameter("J_e", 0.18, "Effective engine inertia (crank, flywheel, converter pump)", q.INERTIA, 0.01, 5.0),
        Parameter("torque_map", DEFAULT_TORQUE_MAP, "Net torque map as text (format: components.maps)", None),
        Parameter("torque_map_file", "", "File with the torque map (overrides torque_map when not empty)", None),
        Parameter("fuel_map", DEFAULT_FUEL_MAP, "Fuel map as text ('none': no fuel output)", None),
        Parameter("fuel_map_file", "", "File with the fuel map (overrides fuel_map when not empty)", None),
        Parameter("idle_speed", 750.0 * RPM, "Idle speed target", q.ANGULAR_VELOCITY, 20.0, 300.0, tunable=True),
        Parameter("idle_kp", 0.3, "Idle governor proportional gain [deg per rad/s]", q.DIMENSIONLESS, 0.0, 100.0,
                  tunable=True),
        Parameter("idle_ki", 1.0, "Idle governor integral gain [deg per rad]", q.DIMENSIONLESS, 0.0, 1000.0,
                  tunable=True),
        Parameter("idle_throttle_max", 15.0, "Largest throttle the idle governor adds", q.THROTTLE_ANGLE, 0.0, 90.0,
                  tunable=True),
        Parameter("w_smooth", 2.0, "Speed scale of the regularised sign of the drag torque", q.ANGULAR_VELOCITY,
                  1e-3, 50.0),
        Parameter("w_start", 750.0 * RPM, "Initial engine speed", q.ANGULAR_VELOCITY, 0.0, 800.0),
        Parameter("w_reverse_limit", 10.0, "Backward speed beyond which the engine reports an error",
                  q.ANGULAR_VELOCITY, 0.0, 1000.0),
        Parameter("rev_limit", 6500.0 * RPM, "Rev limiter: positive torque and fuel fade out over the next 200 rpm",
                  q.ANGULAR_VELOCITY, 100.0, 2000.0, tunable=True),
    )
    STATES = (
        State("w_e", q.ANGULAR_VELOCITY, "Engine speed", 750.0 * RPM, limit=2000.0),
        State("idle_integral", q.ANGLE, "Integral of the idle speed error", 0.0, limit=1e6),
        State("fuel_mass", q.MASS, "Fuel used since the start", 0.0),
        State("E_brake", q.ENERGY, "Net (brake) work of the map torque since the start, integral of T_net w_e",
              0.0, 1e15),
    )
    OUTPUTS = (
        Output("brake_torque", q.TORQUE, "Net (shaft) torque from the map", depends_on=("throttle",)),
        Output("brake_power", q.POWER, "Brake power", depends_on=("throttle",)),
        Output("effective_throttle", q.THROTTLE_ANGLE, "Throttle plus the idle governor's share",
               depends_on=("throttle",)),
        Output("fuel_mass_flow", q.MASS_FLOW_RATE, "Fuel flow from the fuel map", depends_on=("throttle",)),
        Output("fuel_mass_used", q.MASS, "Fuel used since the start"),
        Output("speed_rpm", q.DIMENSIONLESS, "Engine speed in rpm (for plots)"),
        Output("brake_work", q.ENERGY, "Net work of the map torque since the start (friction is inside the map)"),
        Output("kinetic_energy", q.ENERGY, "Kinetic energy of the crank train J_e w_e^2/2"),
    )

    def setup(self):
        self._torque = self._load_map("torque_map", "torque_map_file", ("N.m", "Nm", "N m"))
        self._fuel, self._fuel_kind = None, None
        if not (self.fuel_map.strip().lower() == "none" and not self.fuel_map_file):
            if self.fuel_map.strip() or self.fuel_map_file:
                self._fuel = self._load_map("fuel_map", "fuel_map_file", ("g/s", "kg/s", "g/kWh"))
                unit = (self._fuel_unit or "g/s").replace(" ", "")
                self._fuel_scale = {"g/s": 1e-3, "kg/s": 1.0, "g/kWh": 1e-3 / 3.6e6}[unit]
                self._fuel_kind = "bsfc" if unit == "g/kWh" else "rate"

    def _load_map(self, text_name, file_name, units):
        name = type(self).__name__
        source = file_name if getattr(self, file_name) else text_name
        try:
            text = maps.load_text(getattr(self, file_name)) if getattr(self, file_name) else getattr(self, text_name)
            m = maps.parse_map_text(text)
            unit = (m["unit"] or units[0]).strip()
            if unit.replace(" ", "") not in [u.replace(" ", "") for u in units]:
                raise maps.TableError(f"unit {unit!r} not one of {', '.join(units)}")
            table = maps.Map2D(m["speed"], m["throttle"], m["values"], name=text_name)
        except maps.TableError as exc:
            value = getattr(self, source)
            shown = value if len(value) <= 60 else value[:57] + "..."
            raise ParameterError(name, source, shown, str(exc)) from None
        if text_name == "fuel_map":
            self._fuel_unit = m["unit"]
        return table

    def idle_throttle(self, w, z):
        v = self.idle_kp * (self.idle_speed - w) + self.idle_ki * z
        return 0.0 if v < 0.0 else (self.idle_throttle_max if v > self.idle_throttle_max else v)

    def map_torque(self, w, alpha):
        """The interpolated map itself (no standstill regularisation)."""
        return self._torque(w, alpha)

    def combustion_factor(self, w):
        """Rev limiter (fuel cut): 1 below ``rev_limit``, linear to 0 over the next 200 rpm."""
        r = (self.rev_limit + REV_BAND - w) / REV_BAND
        return 1.0 if r >= 1.0 else (0.0 if r <= 0.0 else r)

    def net_torque(self, w, alpha):
        T = self._torque(w, alpha)
        if w > self.rev_limit:
            # Fuel cut: the torque fades into the closed-throttle drag.
            drag = self._torque(w, self._torque.y[0])
            T = drag + self.combustion_factor(w) * (T - drag)
        if T < 0.0:
            T *= _smooth_sign(w, self.w_smooth)
        return T

    def initial_state(self):
        w = self.w_start
        z = 0.0
        if self.idle_ki > 0.0:
            # Throttle that holds w_start with no load (bisection on the map), as the governor's integral.
            lo, hi = 0.0, self.idle_throttle_max
            if self.net_torque(w, hi) > 0.0 and self.net_torque(w, lo) < 0.0:
                for _ in range(50):
                    mid = 0.5 * (lo + hi)
                    if self.net_torque(w, mid) > 0.0:
                        hi = mid
                    else:
                        lo = mid
                z = max(0.0, (0.5 * (lo + hi) - self.idle_kp * (self.idle_speed - w)) / self.idle_ki)
        return [w, z, 0.0, 0.0]

    def _alpha(self, x, u):
        a = u["throttle"] + self.idle_throttle(x[0], x[1])
        return a if a < 90.0 else 90.0

    def fuel_rate(self, w, alpha, T):
        if self._fuel is None:
            return 0.0
        value = self._fuel(w, alpha) * self._fuel_scale * self.combustion_factor(w)
        if self._fuel_kind == "bsfc":
            P = T * w
            return value * P if P > 0.0 else 0.0
        return value if value > 0.0 else 0.0

    def f(self, t, x, u):
        w = x[0]
        a = self._alpha(x, u)
        T = self.net_torque(w, a)
        e = self.idle_speed - w
        v = self.idle_kp * e + self.idle_ki * x[1]
        dz = e * _windup_factor(v, 0.0, self.idle_throttle_max, e, ANTI_WINDUP_BAND * self.idle_throttle_max)
        return [(T - u["crankshaft.tau"]) / self.J_e, dz, self.fuel_rate(w, a, T), T * w]

    def g(self, t, x, u):
        w = x[0]
        if w < -self.w_reverse_limit:
            raise ValueError(f"engine driven backwards: w_e = {w:.4g} rad/s < -{self.w_reverse_limit:g} rad/s "
                             f"(crankshaft.tau = {u['crankshaft.tau']:.4g} N.m)")
        a = self._alpha(x, u)
        T = self.net_torque(w, a)
        return {
            "crankshaft.w": w, "crankshaft.J": self.J_e, "crankshaft.a": T / self.J_e,
            "brake_torque": T,
            "brake_power": T * w,
            "effective_throttle": a,
            "fuel_mass_flow": self.fuel_rate(w, a, T),
            "fuel_mass_used": x[2],
            "speed_rpm": w / RPM,
            "brake_work": x[3],
            "kinetic_energy": 0.5 * self.J_e * w * w,
        }
