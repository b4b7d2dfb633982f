"""Bevel-gear differential with drive shaft and half shafts (docs/models/differential.md).

Generalised coordinates: side-gear angles phi_L, phi_R
(2 DOF, eq. D1): ``w_DRE = a1 (w_L + w_R)/2`` (drive pinion),
``w_HSE = (w_L + w_R)/2`` (housing), ``w_BEV = a2 (w_L - w_R)/2`` (spider
pinions, spin relative to the housing). Kinetic energy (eq. D2)
``T = 1/2 [A (w_L^2 + w_R^2) + 2 B w_L w_R]`` with

    A = I_DRE a1^2/4 + I_HSE/4 + I_SDG + n I_BEV a2^2/4
    B = I_DRE a1^2/4 + I_HSE/4         - n I_BEV a2^2/4

Spider term: ``n I_BEV a2^2/4`` for ``n`` spider pinions (each spins at
``|w_BEV|``): ``I_BEV a2^2/2`` for two pinions (n = 2, the default).
``I_HSE`` includes the orbiting mass of the pinions.

Equations of motion (eqs. D3-D6: Lagrange's equations, with the losses as
generalised forces from their virtual work, every loss applied as action and
reaction on the two bodies it couples)::

    A dw_L/dt + B dw_R/dt = Q_L,   B dw_L/dt + A dw_R/dt = Q_R
    Q_L = a1 M_DRE/2 - M_L - a1 T_DRE/2 - T_HSE/2 - a2 T_PIN/2 - T_SL/2 + T_SR/2 - F_LSD
    Q_R = a1 M_DRE/2 - M_R - a1 T_DRE/2 - T_HSE/2 + a2 T_PIN/2 + T_SL/2 - T_SR/2 + F_LSD

Loss group 1 (MA_DRE, MA_HSE: taper-roller bearings, ring/pinion mesh, fluid
drag): ``T_DRE(w_DRE)``, ``T_HSE(w_HSE)`` against the casing. Group 2
(MA_HSE/PIN, MA_SDG: spider pinion on its pin, side gears on the housing,
lubricant drag): ``T_PIN(w_BEV)``, ``T_SL(w_L - w_HSE)``, ``T_SR(w_R - w_HSE)``.
All are smooth Coulomb + viscous laws (``components.friction``), so each loss
power ``T * relative speed >= 0``. Because ``w_R - w_HSE = -(w_L - w_HSE)``
exactly, the side-gear terms reduce to ``-T_SL`` on the left and ``-T_SR`` on
the right when left and right friction laws are the same. The Coulomb level
of the side-gear friction may grow with the axle torque (``mu_side``,
thrust-washer friction ~ axial force ~ torque), which gives an open
differential a torque bias ratio ``(1 + mu_side)/(1 - mu_side)`` (eq. D7).
Where a Coulomb level would make the differential mode (inertia ``A - B``)
too stiff for RK4 at ``FRICTION_STEP`` (0.1 ms), the regularisation speed widens
(``friction.stable_v_reg``). The RK4 sub-step the FMU takes follows the
stiffness of the actual parameters and load (``substep_limit``).

Shafts: drive (propeller/output) shaft between the transmission output and the
drive pinion, ``M_DRE = k_drive phi_p + d_drive (w_in - w_DRE)`` (the driving
shaft of Cho & Hedrick 1989; eq. D10), and the half shafts (eq. D11)
``M_L = k_left phi_L + d_left (w_L - w_WHL)``.

Ports and causality: ``input`` (flow in, outputs ``tau`` = drive-shaft torque,
takes the transmission output speed ``input.w``), ``left`` / ``right`` (flow
out, output ``tau`` = half-shaft torque, take the wheel speeds). The stiff
parts (shafts against the small drive-pinion and side-gear inertias) are all
inside this FMU; across the FMU boundaries the shafts meet the transmission
and wheel inertias (omega*h: docs/design/0002-compliance-next-to-the-small-inertia.md).

Variants (``variant``):

* ``open``: the 2-DOF model above.
* ``divided`` (eq. D8): each side gets exactly half of the
  axle torque: the coupling inertia ``B`` is dropped and each side has
  ``A + B`` (``dw/dt = Q / (A + B)``).
* ``limited_slip``: open plus a clutch pack between side gears and housing
  with torque-bias ratio ``bias_ratio`` and ``preload``: locking capacity
  (eq. D9) ``F_c = preload/2 + kappa |a1 M_DRE| / 2``, ``kappa = (TBR-1)/(TBR+1)``, so
  that ``M_slow - M_fast <= preload + kappa |axle torque|`` and, with no
  preload, ``M_slow / M_fast = TBR`` while slipping. The clutch is a
  stick-slip (Karnopp) element: stuck, the side gears turn together and the
  clutch carries the torque needed (no loss); it breaks loose when that
  exceeds ``F_c`` and sticks again when the slip changes sign. (A
  regularised law at these torques would need RK4 sub-steps ~1e-6 s on the
  differential-mode inertia A - B.)
* ``locked``: ``w_L = w_R`` (one DOF, ``2 (A + B) dw/dt = Q_L + Q_R``).

Contact forces (per pinion mesh): ``F_T1`` drive pinion/ring,
``F_T4`` / ``F_T3`` pinions on left / right side gear (tangential, ``n``
meshes per side gear), ``F_T2 = F_T3 + F_T4`` on each pinion pin.

Axial forces (eqs. D12-D13), straight bevel gears, 90 deg shaft angle,
pinion pitch-cone angle ``delta_c = atan(1/a2)``, mean cone radius
``r_cw = r_SDG``. Per mesh the tangential force is ``F_t = T_0/(2 n r_cw)``
for an axle torque ``T_0`` shared equally; the thrust always points away from
the cone apex. Side gear, per mesh: ``F_t tan(alpha)
cos(delta_c) = T_0 tan(alpha) cos(delta_c)/(2 n r_cw)`` (``/8`` four, ``/4`` two
pinions). On one spider pinion the thrusts of its
two meshes (left and right side gear) add:
``(F_T3 + F_T4) tan(alpha) sin(delta_c) = T_0 tan(alpha) sin(delta_c)/(n r_cw)``,
i.e. ``/4`` for four and ``/2`` for two pinions. The total thrust
of a side gear on its washer is ``n`` times its per-mesh value.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from . import quantities as q
from . import shadow
from .declare import Component, Output, Parameter, ParameterError, RotationalPort, State, state_indices
from .friction import coulomb_viscous, stable_v_reg
from .jacobian import StiffJacobian, fastest_eigenvalue

VARIANTS = ("open", "divided", "limited_slip", "locked")
_ALL = ("input.w", "left.w", "right.w")
#: The states ROS2 treats implicitly: drive-shaft twist, side-gear speeds, half-shaft twists.
_STIFF_STATES = (0, 1, 2, 3, 4)


def _on_sides(g):
    """A gradient on (phi_drive, sigma, delta, phi_left, phi_right) -> on the states (phi_drive, w_L, w_R,
    phi_left, phi_right): sigma = (w_L + w_R)/2, delta = (w_L - w_R)/2."""
    return (g[0], 0.5 * (g[1] + g[2]), 0.5 * (g[1] - g[2]), g[3], g[4])


class Solution(NamedTuple):
    """What one solution of the differential's equations gives ``f``, ``g`` and the Jacobian."""

    wL: float  # side-gear speeds [rad/s]
    wR: float
    wH: float  # housing (carrier) speed
    wD: float  # drive-pinion speed a1 wH
    wB: float  # spider-pinion speed
    aL: float  # side-gear accelerations [rad/s2]
    aR: float
    m_in: float  # drive-shaft torque [N.m]
    m_L: float  # half-shaft torques
    m_R: float
    t_D: float  # pinion-bearing and mesh friction torque
    t_SL: float  # side-gear friction torques
    t_SR: float
    f_lsd: float  # limited-slip transfer torque
    dth_p: float  # twist rates of the drive shaft and the half shafts
    dthL: float
    dthR: float
    p_D: float  # loss powers [W]: pinion, housing, spider, side gears, clutch pack, shaft damping
    p_H: float
    p_P: float
    p_S: float
    p_lsd: float
    p_shaft: float
    q_diff: float  # half the difference of the side gears' driving torques
    w_t: float  # drive-shaft input speed (shadow or held)
    sL: float  # left side gear's speed relative to the housing
    t_H: float  # housing-bearing friction torque
    t_P: float  # spider friction torque
    c_side: float  # side-gear Coulomb level
    vr2: float  # regularisation speed of group 2


class BevelDifferential(Component):
    """Bevel-gear differential with drive shaft and half shafts: a two-degree-of-freedom Lagrangian model with
    bearing, mesh and internal friction losses; open, divided, limited-slip or locked.

    Eqs. D1-D13 of docs/models/differential.md.

    Ports ``input`` (flow in, outputs the drive-shaft torque, takes the
    transmission output speed), ``left`` and ``right`` (flow out, output the
    half-shaft torques, take the wheel speeds).
    """

    #: The FMU adapter's default integrator: 1 = ROS2 with the exact Jacobian of ``f_with_jacobian``
    #: (``fmu_adapter.integrators``; L-stable, so the sub-step follows accuracy: one per 2 ms step).
    #: With RK4 (``integrator`` 0) the stiffness-based limit of the actual parameters and load is
    #: ``substep_limit`` (0.68 ms with the defaults, three sub-steps per 2 ms communication step: the
    #: overdamped differential mode, damping 3.5e3 1/s on 1.15e3 rad/s, has the stiffest eigenvalue,
    #: 3.1e3 1/s; the common mode is at 0.96e3 rad/s).
    INTEGRATOR = 1
    #: Largest sub-step (the FMU's ``integrator_step`` default).
    MAX_SUBSTEP = 2e-3
    #: Sub-step for which the group-2 friction regularisation is widened (``friction.stable_v_reg``):
    #: a fixed part of the physics (a design value), independent of the sub-step taken.
    FRICTION_STEP = 1e-4
    #: Mode attributes (saved by the FMU adapter to undo a failed step).
    MODES = ("stuck", "slip_dir")
    DEFAULT_EXPERIMENT = {"start_time": 0.0, "stop_time": 5.0, "step_size": 1e-3}

    PORTS = (
        RotationalPort("input", "in", "tau", "drive shaft from the transmission output", depends_on=("input.w",),
                       shadow=True),
        RotationalPort("left", "out", "tau", "left half shaft to the wheel", depends_on=("left.w",),
                       mean_power=True),
        RotationalPort("right", "out", "tau", "right half shaft to the wheel", depends_on=("right.w",),
                       mean_power=True),
    )
    PARAMETERS = (
        Parameter("variant", "open", "open | divided | limited_slip | locked", None),
        Parameter("a1", 3.08, "Ring-gear (final drive) ratio r_DRN/r_DRE", q.DIMENSIONLESS, 0.5, 20.0),
        Parameter("a2", 1.6, "Bevel ratio r_SDG/r_BEV (side gear over spider pinion)", q.DIMENSIONLESS, 0.2, 10.0),
        Parameter("n_pinions", 2, "Number of spider pinions (2 or 4)", None, 2, 4),
        Parameter("I_DRE", 0.005, "Drive pinion (+ its shaft) inertia", q.INERTIA, 0.0, 10.0),
        Parameter("I_HSE", 0.06, "Housing + ring gear (+ orbiting pinions) inertia", q.INERTIA, 0.0, 10.0),
        Parameter("I_SDG", 0.003, "Side gear (+ inboard joint) inertia, each", q.INERTIA, 1e-6, 10.0),
        Parameter("I_BEV", 0.0003, "Spider pinion inertia about its pin, each", q.INERTIA, 0.0, 10.0),
        Parameter("r_DRE", 0.035, "Drive pinion pitch radius", q.LENGTH, 1e-3, 1.0),
        Parameter("r_SDG", 0.045, "Side-gear mean cone radius (= spider pin radius r_PIN)", q.LENGTH, 1e-3, 1.0),
        Parameter("pressure_angle", math.radians(20.0), "Bevel-gear pressure angle (20 deg)", q.ANGLE,
                  0.0, math.radians(45.0)),
        Parameter("k_drive", 10000.0, "Drive-shaft torsional stiffness", q.ROTATIONAL_STIFFNESS, 1.0, 1e8),
        Parameter("d_drive", 2.0, "Drive-shaft damping", q.ROTATIONAL_DAMPING, 0.0, 1e5),
        Parameter("k_left", 5000.0, "Left half-shaft torsional stiffness", q.ROTATIONAL_STIFFNESS, 1.0, 1e8),
        Parameter("k_right", 5000.0, "Right half-shaft torsional stiffness", q.ROTATIONAL_STIFFNESS, 1.0, 1e8),
        Parameter("d_left", 10.0, "Left half-shaft damping", q.ROTATIONAL_DAMPING, 0.0, 1e5),
        Parameter("d_right", 10.0, "Right half-shaft damping", q.ROTATIONAL_DAMPING, 0.0, 1e5),
        # loss group 1
        Parameter("T_pinion_bearing", 0.5, "Group 1: drive-pinion bearing Coulomb torque", q.TORQUE, 0.0, 1e4),
        Parameter("d_pinion", 0.001, "Group 1: drive-pinion drag", q.ROTATIONAL_DAMPING, 0.0, 100.0),
        Parameter("eta_mesh", 0.98, "Group 1: ring/pinion mesh efficiency (torque side)", q.DIMENSIONLESS, 0.5, 1.0),
        Parameter("T_housing_bearing", 1.0, "Group 1: housing bearing Coulomb torque", q.TORQUE, 0.0, 1e4),
        Parameter("d_housing", 0.005, "Group 1: housing/ring churning drag", q.ROTATIONAL_DAMPING, 0.0, 100.0),
        # loss group 2
        Parameter("T_spider", 0.5, "Group 2: spider pinions on pins, total Coulomb torque", q.TORQUE, 0.0, 1e4),
        Parameter("d_spider", 0.0005, "Group 2: spider pinion drag, total", q.ROTATIONAL_DAMPING, 0.0, 100.0),
        Parameter("T_side", 1.0, "Group 2: side gear on housing Coulomb torque, each", q.TORQUE, 0.0, 1e4),
        Parameter("mu_side", 0.0, "Group 2: load-dependent side-gear friction (fraction of axle torque/2)",
                  q.DIMENSIONLESS, 0.0, 0.9),
        Parameter("d_side", 0.001, "Group 2: side gear drag, each", q.ROTATIONAL_DAMPING, 0.0, 100.0),
        Parameter("w_reg", 0.5, "Friction regularisation speed", q.ANGULAR_VELOCITY, 1e-4, 100.0),
        # limited slip
        Parameter("bias_ratio", 2.0, "Limited slip: torque bias ratio M_slow/M_fast", q.DIMENSIONLESS, 1.0, 20.0),
        Parameter("preload", 30.0, "Limited slip: locking torque M_slow - M_fast at zero input", q.TORQUE,
                  0.0, 1e4),
    )
    STATES = (
        State("phi_drive", q.ANGLE, "Drive-shaft twist (transmission output - drive pinion)"),
        State("w_L", q.ANGULAR_VELOCITY, "Left side-gear speed", 0.0, 1e5),
        State("w_R", q.ANGULAR_VELOCITY, "Right side-gear speed", 0.0, 1e5),
        State("phi_left", q.ANGLE, "Left half-shaft twist (side gear - wheel)"),
        State("phi_right", q.ANGLE, "Right half-shaft twist (side gear - wheel)"),
        State("phi_spider", q.ANGLE, "Spider-pinion rotation angle relative to the housing"),
        State("E_loss", q.ENERGY, "Energy dissipated (all losses, shaft damping included)", 0.0, 1e15),
    ) + shadow.states(PORTS)
    OUTPUTS = (
        Output("side_gear_torque_left", q.TORQUE, "Left half-shaft torque M_SDGL", ("left.w",)),
        Output("side_gear_torque_right", q.TORQUE, "Right half-shaft torque M_SDGR", ("right.w",)),
        Output("drive_torque", q.TORQUE, "Drive-shaft torque on the pinion M_DRE", ("input.w",)),
        Output("w_side_left", q.ANGULAR_VELOCITY, "Left side-gear speed"),
        Output("w_side_right", q.ANGULAR_VELOCITY, "Right side-gear speed"),
        Output("w_housing", q.ANGULAR_VELOCITY, "Housing speed (w_L + w_R)/2"),
        Output("w_drive_pinion", q.ANGULAR_VELOCITY, "Drive pinion speed a1 w_housing"),
        Output("w_spider", q.ANGULAR_VELOCITY, "Spider-pinion speed a2 (w_L - w_R)/2"),
        Output("spider_angle", q.ANGLE, "Spider-pinion rotation angle"),
        Output("F_T1", q.FORCE, "Tangential force drive pinion / ring gear", _ALL),
        Output("F_T2", q.FORCE, "Pin force on one spider pinion (F_T3 + F_T4)", _ALL),
        Output("F_T3", q.FORCE, "Tangential force spider pinion / right side gear, per mesh", _ALL),
        Output("F_T4", q.FORCE, "Tangential force spider pinion / left side gear, per mesh", _ALL),
        Output("axial_side_mesh_left", q.FORCE, "Axial force on the left side gear per mesh", _ALL),
        Output("axial_side_mesh_right", q.FORCE, "Axial force on the right side gear per mesh", _ALL),
        Output("axial_side_left", q.FORCE, "Total axial force on the left side gear (n meshes)", _ALL),
        Output("axial_side_right", q.FORCE, "Total axial force on the right side gear (n meshes)", _ALL),
        Output("axial_pinion", q.FORCE, "Axial force on one spider pinion, both meshes", _ALL),
        Output("lsd_torque", q.TORQUE, "Limited-slip / locking transfer torque (M_slow - M_fast)/2", _ALL),
        Output("loss_drive_pinion", q.POWER, "Group 1: drive-pinion bearings + mesh + drag", ("input.w",)),
        Output("loss_housing", q.POWER, "Group 1: housing bearings + drag"),
        Output("loss_spider", q.POWER, "Group 2: spider pinions on pins", ("input.w",)),
        Output("loss_side_gears", q.POWER, "Group 2: side gears on housing", ("input.w",)),
        Output("loss_lsd", q.POWER, "Limited-slip clutch pack", ("input.w",)),
        Output("loss_shafts", q.POWER, "Damping of drive and half shafts", _ALL),
        Output("loss_group1", q.POWER, "Loss group 1 (bearings, ring mesh, drag)", ("input.w",)),
        Output("loss_group2", q.POWER, "Loss group 2 (spider/side-gear friction, LSD)", ("input.w",)),
        Output("power_loss", q.POWER, "Total dissipated power", _ALL),
        Output("kinetic_energy", q.ENERGY, "Kinetic energy of the gear train"),
        Output("potential_energy", q.ENERGY, "Elastic energy of the shafts"),
    )

    # ------------------------------------------------------------------ setup
    def setup(self):
        name = type(self).__name__
        if self.variant not in VARIANTS:
            raise ParameterError(name, "variant", self.variant, f"expected one of {', '.join(VARIANTS)}")
        if self.n_pinions not in (2, 3, 4):
            raise ParameterError(name, "n_pinions", self.n_pinions, "expected 2, 3 or 4")
        a1, a2, n = self.a1, self.a2, self.n_pinions
        common = self.I_DRE * a1 * a1 / 4.0 + self.I_HSE / 4.0
        spider = n * self.I_BEV * a2 * a2 / 4.0
        self.A = common + self.I_SDG + spider
        self.B = common - spider
        self.det = self.A * self.A - self.B * self.B
        if self.A + self.B <= 0.0 or self.det <= 0.0:
            raise ParameterError(name, "I_SDG", self.I_SDG, "the inertia matrix [[A, B], [B, A]] is not positive")
        self.kappa = (self.bias_ratio - 1.0) / (self.bias_ratio + 1.0)
        self.delta_c = math.atan(1.0 / a2)
        tan_a = math.tan(self.pressure_angle)
        self.k_side_axial = tan_a * math.cos(self.delta_c)
        self.k_pin_axial = tan_a * math.sin(self.delta_c)
        self.r_bev = self.r_SDG / a2
        # inertia of the differential mode (w_L - w_R)/2, on which the group-2 friction acts
        self.J_diff = self.A - self.B
        # discrete modes of the limited-slip clutch (stick-slip)
        self.stuck = self.variant == "limited_slip"
        self.slip_dir = 0.0
        self._code = VARIANTS.index(self.variant)
        self._loss_mesh = 1.0 - self.eta_mesh
        self._g2_spider = 0.5 * a2 * a2 * self.T_spider
        self._vr2_scale = self.FRICTION_STEP / self.J_diff
        # stiffness bounds for substep_limit (module docstring; the differential mode d = (w_L - w_R)/2 on
        # A - B, the common mode on A + B)
        self._lam_d = (self.d_left + self.d_right + a2 * a2 * self.d_spider + 2.0 * self.d_side) / (2.0 * self.J_diff)
        self._om_d = math.sqrt((self.k_left + self.k_right) / (2.0 * self.J_diff))
        amb = self.A + self.B
        self._lam_c = (0.5 * a1 * a1 * self.d_drive + 0.5 * (self.d_left + self.d_right)
                       + 0.5 * a1 * a1 * self.d_pinion + 0.5 * self.d_housing
                       + 0.5 * self.T_housing_bearing / self.w_reg) / amb
        self._om_c = math.sqrt((0.5 * a1 * a1 * self.k_drive + 0.5 * (self.k_left + self.k_right)) / amb)
        self._amb = amb
        self._spider_row = ((1, 0.5 * a2), (2, -0.5 * a2))     # d(spider angle)/dt = w_BEV
        self._shadow = shadow.ShadowPorts(self.PORTS, self.STATES)

    def substep_limit(self, t, x, u) -> float:
        """Largest RK4 sub-step with every eigenvalue mu inside h |mu| <= 2.1 (RK4's region reaches 2.78
        on the real and 2.83 on the imaginary axis, and at least 2.62 in every direction between): each
        mode (the differential mode d and the common mode c) taken as a damped oscillator with damping
        rate lambda (damping / inertia, friction slopes T_c / v_reg included at the actual load) and
        undamped frequency omega, whose fastest eigenvalue is ``lambda/2 + sqrt(lambda^2/4 - omega^2)``
        when overdamped and ``omega`` otherwise."""
        m_in = self.k_drive * x[PHI_DRIVE] + self.d_drive * (self._shadow.speeds(x, u)[0] - self.a1 * 0.5 * (x[W_L] + x[W_R]))
        c_side = self.T_side + 0.5 * self.mu_side * self.a1 * abs(m_in)
        vr2 = max(self.w_reg, (self._g2_spider + c_side) * self._vr2_scale)
        lam_d = self._lam_d + (self.a2 * self.a2 * self.T_spider + 2.0 * c_side) / (vr2 * 2.0 * self.J_diff)
        lam_c = self._lam_c + 0.5 * self.a1 * self.a1 * (self.T_pinion_bearing + self._loss_mesh * abs(m_in)) \
            / (self.w_reg * self._amb)
        return 2.1 / max(fastest_eigenvalue(lam_d, self._om_d), fastest_eigenvalue(lam_c, self._om_c))

    # ------------------------------------------------------------------ dynamics
    def _solve(self, x, u):
        """Everything f and g need: accelerations, torques, friction, losses (a :class:`Solution`)."""
        a1, a2 = self.a1, self.a2
        th_p, wL, wR, thL, thR = x[PHI_DRIVE], x[W_L], x[W_R], x[PHI_LEFT], x[PHI_RIGHT]
        w_t, wWL, wWR = self._shadow.speeds(x, u)
        wH = 0.5 * (wL + wR)
        wD = a1 * wH
        wB = 0.5 * a2 * (wL - wR)
        sL, sR = wL - wH, wR - wH
        m_in = self.k_drive * th_p + self.d_drive * (w_t - wD)
        m_L = self.k_left * thL + self.d_left * (wL - wWL)
        m_R = self.k_right * thR + self.d_right * (wR - wWR)
        m_axle = a1 * abs(m_in)
        vr = self.w_reg
        # group 1
        t_D = coulomb_viscous(wD, self.T_pinion_bearing + (1.0 - self.eta_mesh) * abs(m_in), self.d_pinion, vr)
        t_H = coulomb_viscous(wH, self.T_housing_bearing, self.d_housing, vr)
        # group 2 (regularisation widened where a Coulomb level would be too stiff for RK4)
        h = self.FRICTION_STEP
        c_pin = self.T_spider
        c_side = self.T_side + 0.5 * self.mu_side * m_axle
        # T_PIN acts on w_BEV = a2 (w_L - w_R)/2, T_S on (w_L - w_R)/2: inertia (A - B)/a2^2 resp. (A - B)
        # both act on the differential mode d = (w_L - w_R)/2 (inertia A - B) with the slope
        # (a2^2/2 c_pin + c_side)/v_reg: one regularisation speed for group 2
        vr2 = stable_v_reg(vr, 0.5 * a2 * a2 * c_pin + c_side, self.J_diff, h)
        t_P = coulomb_viscous(wB, c_pin, self.d_spider, vr2)
        t_SL = coulomb_viscous(sL, c_side, self.d_side, vr2)
        t_SR = coulomb_viscous(sR, c_side, self.d_side, vr2)
        base = 0.5 * a1 * m_in - 0.5 * a1 * t_D - 0.5 * t_H
        fr = 0.5 * a2 * t_P + 0.5 * (t_SL - t_SR)        # transfer: -fr on left, +fr on right
        qL = base - m_L - fr
        qR = base - m_R + fr
        variant = self.variant
        f_lsd = 0.0
        if variant == "open":
            aL = (self.A * qL - self.B * qR) / self.det
            aR = (self.A * qR - self.B * qL) / self.det
        elif variant == "divided":
            aL = qL / (self.A + self.B)
            aR = qR / (self.A + self.B)
        elif variant == "locked" or self.stuck:
            aL = aR = (qL + qR) / (2.0 * (self.A + self.B))
            f_lsd = 0.5 * (qL - qR)                      # transfer torque that keeps w_L = w_R
        else:                                           # limited slip, slipping
            f_lsd = self.lsd_capacity(m_in) * self.slip_dir
            aL = (self.A * (qL - f_lsd) - self.B * (qR + f_lsd)) / self.det
            aR = (self.A * (qR + f_lsd) - self.B * (qL - f_lsd)) / self.det
        p_D, p_H = t_D * wD, t_H * wH
        p_P, p_S = t_P * wB, t_SL * sL + t_SR * sR
        p_lsd = f_lsd * (wL - wR) if (variant == "limited_slip" and not self.stuck) else 0.0
        p_shaft = (self.d_drive * (w_t - wD) ** 2 + self.d_left * (wL - wWL) ** 2
                   + self.d_right * (wR - wWR) ** 2)
        return Solution(wL=wL, wR=wR, wH=wH, wD=wD, wB=wB, aL=aL, aR=aR, m_in=m_in, m_L=m_L, m_R=m_R, t_D=t_D,
                        t_SL=t_SL, t_SR=t_SR, f_lsd=f_lsd, dth_p=w_t - wD, dthL=wL - wWL, dthR=wR - wWR,
                        p_D=p_D, p_H=p_H, p_P=p_P, p_S=p_S, p_lsd=p_lsd, p_shaft=p_shaft,
                        q_diff=0.5 * (qL - qR), w_t=w_t, sL=sL, t_H=t_H, t_P=t_P, c_side=c_side, vr2=vr2)

    def lsd_capacity(self, m_in: float) -> float:
        """Largest transfer torque (M_slow - M_fast)/2 of the clutch pack at drive-shaft torque ``m_in``."""
        return 0.5 * self.preload + 0.5 * self.kappa * self.a1 * abs(m_in)

    def begin_step(self, t, h, x, u):
        return self._shadow.begin(h, x, u)

    def f(self, t, x, u):
        return self._derivatives(x, u, self._solve(x, u))

    def _derivatives(self, x, u, s):
        p_loss = s.p_D + s.p_H + s.p_P + s.p_S + s.p_lsd + s.p_shaft
        return [s.dth_p, s.aL, s.aR, s.dthL, s.dthR, s.wB, p_loss] + \
            self._shadow.rates(x, u, (s.m_in, s.m_L, s.m_R))

    def f_with_jacobian(self, t, x, u, jacobian=True):
        """``(f, StiffJacobian)`` for the adapter's ROS2 (``fmu_adapter.integrators``): the exact
        Jacobian (``_jacobian``) on the shaft twists and the side-gear speeds (states 0-4: the shafts
        against the small drive-pinion and side-gear inertias, the overdamped differential mode) as one
        dense block, with the spider angle's and the loss energy's rows as tails (and with
        ``components.shadow``: the input's shadow speed a sixth stiff state, the ports' step integrals of
        torque and power more tails). No non-smooth law
        switches inside a step (the friction laws are smooth; the limited-slip clutch changes mode in
        ``discrete_update``): pattern 0. ``jacobian=False``: ``(f, 0)``."""
        s = self._solve(x, u)
        f = self._derivatives(x, u, s)
        return (f, self._jacobian(s, u)) if jacobian else (f, 0)

    def _jacobian(self, s, u):
        """d f / d(phi_drive, w_L, w_R, phi_left, phi_right) at the state ``_solve`` described in ``s``:
        the chain rule through ``_solve`` (checked against forward differences in the tests). The
        partials of the internal quantities are written on (phi_drive, sigma, delta) with sigma =
        (w_L + w_R)/2 (the housing speed) and delta = (w_L - w_R)/2 (the differential mode), where
        they are sparse; d/dw_L = (d/dsigma + d/ddelta)/2, d/dw_R = (d/dsigma - d/ddelta)/2."""
        a1, a2, A, B, det = self.a1, self.a2, self.A, self.B, self.det
        vr, vr2, m_in = self.w_reg, s.vr2, s.m_in
        wD, wH, wB, sL = s.wD, s.wH, s.wB, s.sL
        sgn = 1.0 if m_in > 0.0 else (-1.0 if m_in < 0.0 else 0.0)
        h = 0.5 * a1
        kd, dd = self.k_drive, self.d_drive
        # m_in = (kd, -dd a1, 0); each friction law: its slope on its speed plus its load term on m_in
        th = math.tanh(wD / vr)
        c_D = self.T_pinion_bearing + (1.0 - self.eta_mesh) * abs(m_in)
        sD, tDm = c_D * (1.0 - th * th) / vr + self.d_pinion, th * (1.0 - self.eta_mesh) * sgn
        th = math.tanh(wH / vr)
        sH = self.T_housing_bearing * (1.0 - th * th) / vr + self.d_housing
        d_c_side = 0.5 * self.mu_side * a1 * sgn
        # vr2 = max(w_reg, (a2^2 T_spider / 2 + c_side) FRICTION_STEP / J_diff): load-dependent where widened
        d_vr2 = d_c_side * self.FRICTION_STEP / self.J_diff if vr2 > vr else 0.0
        th = math.tanh(wB / vr2)
        sech2 = 1.0 - th * th
        sP, Pm = self.T_spider * sech2 / vr2 + self.d_spider, -self.T_spider * wB * sech2 / (vr2 * vr2) * d_vr2
        th = math.tanh(sL / vr2)
        sech2 = 1.0 - th * th
        c_side = s.c_side
        sS, Sm = c_side * sech2 / vr2 + self.d_side, th * d_c_side - c_side * sL * sech2 / (vr2 * vr2) * d_vr2
        # on (phi_drive, sigma, delta): t_D, t_H, t_P, t_SL, then fr = a2/2 t_P + t_SL and base
        tD = (tDm * kd, sD * a1 - tDm * dd * a1, 0.0)
        tP = (Pm * kd, -Pm * dd * a1, sP * a2)
        tS = (Sm * kd, -Sm * dd * a1, sS)
        fr = (0.5 * a2 * tP[0] + tS[0], 0.5 * a2 * tP[1] + tS[1], 0.5 * a2 * tP[2] + tS[2])
        base = (h * kd - h * tD[0], -h * dd * a1 - h * tD[1] - 0.5 * sH, 0.0)
        dL, dR, kL, kR = self.d_left, self.d_right, self.k_left, self.k_right
        # q_L = base - m_L - fr, q_R = base - m_R + fr on (phi_drive, sigma, delta, phi_left, phi_right)
        qL = (base[0] - fr[0], base[1] - fr[1] - dL, -fr[2] - dL, -kL, 0.0)
        qR = (base[0] + fr[0], base[1] + fr[1] - dR, fr[2] + dR, 0.0, -kR)
        variant, f_lsd = self.variant, s.f_lsd
        df = None
        if variant == "open":
            cL, cR = (A / det, -B / det), (-B / det, A / det)
        elif variant == "divided":
            cL, cR = (1.0 / (A + B), 0.0), (0.0, 1.0 / (A + B))
        elif variant == "locked" or self.stuck:
            cL = cR = (0.5 / (A + B), 0.5 / (A + B))
        else:                                               # limited slip, slipping: q_L - f, q_R + f
            cL, cR = (A / det, -B / det), (-B / det, A / det)
            k_f = 0.5 * self.kappa * a1 * sgn * self.slip_dir
            df = (k_f * kd, -k_f * dd * a1, 0.0, 0.0, 0.0)
            qL = tuple(a - b for a, b in zip(qL, df))
            qR = tuple(a + b for a, b in zip(qR, df))
        aL = tuple(cL[0] * a + cL[1] * b for a, b in zip(qL, qR))
        aR = tuple(cR[0] * a + cR[1] * b for a, b in zip(qL, qR))
        # the loss power p_D + p_H + p_P + p_S + p_lsd + p_shaft on (phi_drive, sigma, delta)
        t_D, t_H, t_P, t_SL = s.t_D, s.t_H, s.t_P, s.t_SL
        loss = [wD * tD[0] + wB * tP[0] + 2.0 * sL * tS[0],
                wD * tD[1] + t_D * a1 + wH * sH + t_H + wB * tP[1] + 2.0 * sL * tS[1]
                - 2.0 * dd * s.dth_p * a1 + 2.0 * dL * s.dthL + 2.0 * dR * s.dthR,
                wB * tP[2] + t_P * a2 + 2.0 * sL * tS[2] + 2.0 * t_SL
                + 2.0 * dL * s.dthL - 2.0 * dR * s.dthR, 0.0, 0.0]
        if df is not None:
            loss = [a + (s.wL - s.wR) * b for a, b in zip(loss, df)]
            loss[2] += 2.0 * f_lsd
        rows = ((0.0, -h, -h, 0.0, 0.0), _on_sides(aL), _on_sides(aR),
                (0.0, 1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0, 0.0))
        loss = _on_sides(loss)
        # the input port's step integrals of M_DRE and M_DRE w_in (components.shadow): tails
        k_in = self._shadow.state(0)
        w_in, m_in = s.w_t, s.m_in
        grad_m = self._grad_m_in()                                      # d M_DRE / d(stiff states)
        grad_p = tuple(w_in * g for g in grad_m)                        # d (M_DRE w_in) / d(stiff states)
        stiff, dense = _STIFF_STATES, rows
        J_in = u.get("input.J", 0.0)
        if J_in > 0.0:
            # the input's shadow speed w_s as a sixth stiff state: it enters only through M_DRE (as
            # d_drive w_s, where the drive-shaft twist enters as k_drive phi_drive: its column is the
            # twist's scaled by d_drive / k_drive), the twist's rate (1) and the shaft damping loss; its
            # own rate is a - M_DRE / J
            kd, dd = self.k_drive, self.d_drive
            c = dd / kd
            grad_m += (dd,)
            grad_p += (w_in * dd + m_in,)
            dense = (rows[0] + (1.0,), rows[1] + (c * rows[1][0],), rows[2] + (c * rows[2][0],),
                     rows[3] + (0.0,), rows[4] + (0.0,), tuple(-g / J_in for g in grad_m))
            loss += (c * loss[0] + 2.0 * dd * s.dth_p,)
            stiff += (k_in,)
        tails = ((5, self._spider_row), (6, tuple(zip(stiff, loss))),
                 (k_in + 1, tuple(zip(stiff, grad_m))), (k_in + 2, tuple(zip(stiff, grad_p))))
        return StiffJacobian((), None, 0.0, tails + self._half_shaft_tails(s), 0, (stiff, dense))

    def _grad_m_in(self):
        """d M_DRE / d(phi_drive, w_L, w_R, phi_left, phi_right)."""
        dd, a1 = self.d_drive, self.a1
        return (self.k_drive, -0.5 * dd * a1, -0.5 * dd * a1, 0.0, 0.0)

    def _half_shaft_tails(self, s):
        """Rows of the step integrals of the half-shaft torques and powers (``mean_power`` ports, at the
        held wheel speeds): ``M_L = k_left phi_left + d_left (w_L - w_wheel)``, likewise right."""
        out = ()
        for k, w_state, phi_state, kk, dd, w_wheel in (
                (self._shadow.state(1), 1, 3, self.k_left, self.d_left, s.wL - s.dthL),
                (self._shadow.state(2), 2, 4, self.k_right, self.d_right, s.wR - s.dthR)):
            out += ((k + 1, ((w_state, dd), (phi_state, kk))),
                    (k + 2, ((w_state, w_wheel * dd), (phi_state, w_wheel * kk))))
        return out

    def discrete_update(self, t, x, u):
        for name in _ALL:
            if not math.isfinite(u[name]):
                raise ValueError(f"{type(self).__name__}: input '{name}' = {u[name]!r} is not a finite number")
        variant = self.variant
        if variant == "locked" or (variant == "limited_slip" and self.stuck):
            if x[W_L] != x[W_R]:                               # project onto w_L = w_R (plastic, loss into E_loss)
                x = self._stick(x)
            if variant == "limited_slip":
                sol = self._solve(x, u)
                q_diff = sol.q_diff
                if abs(q_diff) > self.lsd_capacity(sol.m_in):
                    self.stuck, self.slip_dir = False, (1.0 if q_diff > 0.0 else -1.0)
        elif variant == "limited_slip":
            if (x[W_L] - x[W_R]) * self.slip_dir <= 0.0:       # slip reversed: the clutch sticks
                self.stuck, self.slip_dir = True, 0.0
                x = self._stick(x)
        return x

    def _stick(self, x):
        w = 0.5 * (x[W_L] + x[W_R])
        de = 0.25 * (self.A - self.B) * (x[W_L] - x[W_R]) ** 2   # energy of the differential mode removed
        x = list(x)
        x[W_L] = x[W_R] = w
        x[E_LOSS] += de
        return x

    # ------------------------------------------------------------------ outputs
    def kinetic_energy(self, x) -> float:
        wL, wR = x[W_L], x[W_R]
        if self.variant == "divided":
            return 0.5 * (self.A + self.B) * (wL * wL + wR * wR)
        return 0.5 * (self.A * (wL * wL + wR * wR) + 2.0 * self.B * wL * wR)

    def potential_energy(self, x) -> float:
        return 0.5 * (self.k_drive * x[PHI_DRIVE] ** 2 + self.k_left * x[PHI_LEFT] ** 2 + self.k_right * x[PHI_RIGHT] ** 2)

    def g(self, t, x, u):
        s = self._solve(x, u)
        n, r = self.n_pinions, self.r_SDG
        aL, aR = s.aL, s.aR
        a_D = self.a1 * 0.5 * (aL + aR)
        # torque the pinions deliver to each side gear (its inertia, the half shaft, its friction, the LSD)
        m_sg_L = self.I_SDG * aL + s.m_L + s.t_SL + s.f_lsd
        m_sg_R = self.I_SDG * aR + s.m_R + s.t_SR - s.f_lsd
        f_t4 = m_sg_L / (n * r)
        f_t3 = m_sg_R / (n * r)
        f_t1 = (s.m_in - s.t_D - self.I_DRE * a_D) / self.r_DRE
        g1 = s.p_D + s.p_H
        g2 = s.p_P + s.p_S + s.p_lsd
        return self._shadow.outputs(x, u, (s.m_in, s.m_L, s.m_R), {
            "side_gear_torque_left": s.m_L, "side_gear_torque_right": s.m_R, "drive_torque": s.m_in,
            "w_side_left": s.wL, "w_side_right": s.wR, "w_housing": s.wH,
            "w_drive_pinion": s.wD, "w_spider": s.wB, "spider_angle": x[PHI_SPIDER],
            "F_T1": f_t1, "F_T2": f_t3 + f_t4, "F_T3": f_t3, "F_T4": f_t4,
            "axial_side_mesh_left": abs(f_t4) * self.k_side_axial,
            "axial_side_mesh_right": abs(f_t3) * self.k_side_axial,
            "axial_side_left": n * abs(f_t4) * self.k_side_axial,
            "axial_side_right": n * abs(f_t3) * self.k_side_axial,
            "axial_pinion": (abs(f_t3) + abs(f_t4)) * self.k_pin_axial,
            "lsd_torque": s.f_lsd,
            "loss_drive_pinion": s.p_D, "loss_housing": s.p_H, "loss_spider": s.p_P,
            "loss_side_gears": s.p_S, "loss_lsd": s.p_lsd, "loss_shafts": s.p_shaft,
            "loss_group1": g1, "loss_group2": g2, "power_loss": g1 + g2 + s.p_shaft,
            "kinetic_energy": self.kinetic_energy(x), "potential_energy": self.potential_energy(x),
        })


#: state indices, from the order of ``BevelDifferential.STATES`` (never typed by hand)
PHI_DRIVE, W_L, W_R, PHI_LEFT, PHI_RIGHT, PHI_SPIDER, E_LOSS = state_indices(
    BevelDifferential.STATES, "phi_drive", "w_L", "w_R", "phi_left", "phi_right", "phi_spider", "E_loss")
