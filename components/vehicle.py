"""Vehicle body: longitudinal dynamics on four wheels with tyres, brakes, road load and curves.

Equations: docs/models/vehicle.md (V1)-(V17); Gillespie (1992), Wong (2001), Rajamani (2012),
Pacejka (2012):

* body (V1):  ``m dv/dt = sum_i lambda_i F_x,i - F_a - m g sin(theta)``
  (``lambda_i`` = 1 straight ahead; in a curve see below);
* wheels (V2): ``J_w dw_i/dt = T_s,i - r F_x,i - M_r,i - T_b,i``, with the
  half-shaft torque ``T_s,i`` = the port torque ``wheel_XX.tau``;
* tyres (V4)-(V6): transient slip + magic formula (``components.tyre``);
* road load (V7)-(V12): drag, rolling resistance (f F_z / SAE J2452 / EPA A + B v + C v^2)
  and grade (``components.road_load``);
* normal loads (V3): static axle split, longitudinal load transfer, grade;
* brakes (V13)-(V14): a friction brake per wheel that holds the wheel within its capacity (no modes);
* curves (V15)-(V16): wheel contact-point speeds from yaw rate and side slip.

See the ``Vehicle`` docstring for the details, the choices and the defaults' sources.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from . import quantities as q
from . import road_load as rl
from . import tyre
from .declare import Component, Input, Output, Parameter, ParameterError, RotationalPort, State, state_indices
from .jacobian import Pair, StiffJacobian

#: Path curvature 1/R [1/m] (left turn positive). 1/m has no quantity in the shared table.
CURVATURE = q.Quantity("Curvature", "1/m", {"m": -1})
#: N s^2/m^2 (= kg/m): the quadratic road-load coefficient C of F = A + B v + C v^2.
QUADRATIC_DRAG = q.Quantity("QuadraticDragCoefficient", "N.s2/m2", {"kg": 1, "m": -1})
RATE = q.Quantity("Rate", "1/s", {"s": -1})

WHEELS = ("FL", "FR", "RL", "RR")
#: |1/R| limit: R >= 5 m keeps every wheel rolling forwards for |beta| <= 0.5 rad.
CURVATURE_MAX = 0.2
#: Below this speed a yaw-rate input is converted to curvature with this speed (see Vehicle).
V_CURVE_MIN = 1.0
#: Regularisation speed of the rolling-resistance sign [m/s] (tanh(r w / V_ROLL_EPS)).
V_ROLL_EPS = 0.05
#: A torque on an undriven wheel's port larger than this is a wiring error [N.m].
UNDRIVEN_TORQUE_TOL = 1e-9

#: Inputs that the tyre forces and normal loads depend on directly (output dependencies).
_CURVE = ("curvature", "yaw_rate", "beta")
_LOAD = ("grade",) + _CURVE

_DRIVEN = {0: (1.0, 1.0, 0.0, 0.0), 1: (0.0, 0.0, 1.0, 1.0), 2: (1.0, 1.0, 1.0, 1.0)}
_AXLE_NAMES = {0: "front", 1: "rear", 2: "both"}

# EPA target coefficients of the 2012 Ford Fusion (3625 lb test weight) as used in NREL
# FASTSim's thermal-tuning script: A = 35.55 lbf, B = 0.2159 lbf/mph, C = 0.0182 lbf/mph^2.
_EPA_A, _EPA_B, _EPA_C = rl.epa_to_si(35.55, 0.2159, 0.0182)


def _p(name, default, doc, quantity=q.DIMENSIONLESS, lo=-math.inf, hi=math.inf, tunable=False):
    return Parameter(name, default, doc, quantity, lo, hi, tunable)


class Evaluation(NamedTuple):
    """What one evaluation of the vehicle's equations gives ``f`` and ``g`` (per-wheel values FL, FR, RL, RR)."""

    deriv: list            # dx/dt, in the order of STATES
    theta: float           # road grade angle [rad]
    v_ground: list         # contact-point speeds [m/s]
    fx: list               # longitudinal tyre forces [N]
    fz: list               # normal loads [N]
    brake_torque: list     # [N.m]
    roll_moment: list      # rolling-resistance moments [N.m]
    f_drag: float          # [N]
    f_grade: float         # [N]
    p_traction: float      # powers [W]
    p_drag: float
    p_roll: float
    p_brake: float
    p_slip: float
    p_grade: float
    jacobian: object       # StiffJacobian (f_with_jacobian), or its pattern bits only


class Vehicle(Component):
    """Vehicle body with four wheels, magic-formula tyres, holding friction brakes, road load and curves.

    **Ports** ``wheel_FL``, ``wheel_FR``, ``wheel_RL``, ``wheel_RR`` (flow in, output the
    wheel speed ``w`` [rad/s], take the half-shaft torque ``tau`` [N.m]): connect a
    differential's ``left``/``right`` to the driven axle. All four ports exist whatever
    the drive; an unconnected port reads tau = 0. ``driven_axle`` (0 front = default,
    1 rear, 2 both) names the driven wheels: a non-zero torque arriving at an undriven
    wheel's port is a wiring error and the step is refused (fmi2Discard, with a message).

    **Body** (V1): ``m dv/dt = sum lambda_i F_x,i - F_a - m g sin(theta)``, position
    ``ds/dt = v``. Grade ``theta`` = input ``grade`` [rad] + the ``grade_profile`` over
    distance (String ``"s0:g0, s1:g1, ..."``, s in m, g in percent = 100 tan(theta),
    linear in s, held beyond the ends; empty = flat).

    **Aerodynamic drag** (V7): ``F_a = 0.5 rho C_d A_F (v + v_wind)|v + v_wind|``,
    v_wind > 0 a head wind. ``A_F = 0`` takes the estimate (V8)
    ``A_F = 1.6 + 0.00056 (m - 765)`` m^2 (Wong 2001, quoted by Rajamani 2012; meant for 800..2000 kg).

    **Normal loads** (V3): static split ``F_zF0 = m g cos(theta) l_R / L``; longitudinal load
    transfer ``-(h/L) sum lambda_i F_x,i`` (= -(h/L)(m a + F_a + m g sin(theta)): inertia,
    drag and grade all taken at the CoG height) on the front axle, solved exactly with
    the tyre forces (they are linear in F_z); left/right equal (no lateral transfer);
    clamped to 0 <= F_zF <= m g cos(theta) (wheel lift).

    **Tyres** (V4)-(V6), ``components.tyre``: transient slip
    ``sigma dkappa_i/dt = (r w_i - v_i) - max(|v_i|, |r w_i|) kappa_i`` (the textbook form has |v|;
    this one's steady state is Rajamani's bounded slip ratio, see ``tyre``) and
    ``F_x,i = F_z,i mu_i [MF(kappa_i) + d_n sigma dkappa_i/dt (1 - excess_i)]``, bounded by the
    peak ``mu_i F_z,i max(MF)``. MF is Pacejka's magic formula (``mf_B, mf_C, mf_D, mf_E``, or
    ``tyre_preset`` 1 dry, 2 wet, 3 snow, 4 ice; 0 = the four parameters); ``mu_FL..mu_RR``
    (0..2, tunable: a split-mu patch is an event) scale it per wheel (Pacejka's lambda_mu).
    The term ``d_n sigma dkappa/dt`` is carcass damping on the deflection rate
    (``tyre_damping`` [N s/m] per wheel at the static load; d_n = tyre_damping / (m g / 4)):
    it vanishes in steady rolling, so the steady force is the magic formula exactly, and it
    damps the otherwise undamped tyre-spring oscillation at standstill (after Pacejka's
    low-speed damping); it is off where the contact patch slides (``tyre.excess``). Below
    2 m/s the deflection of a sliding patch is limited to that at the friction peak.

    **Rolling resistance** ``road_load_model``: 0 (V9) ``R_x,i = f F_z,i`` with
    ``f = f_roll`` or a road ``surface`` preset (1..6, middle of each range of f);
    1 (V10) SAE J2452 ``P^alpha F_z^beta (a + b V + c V^2)`` (kPa, N, km/h);
    2 (V11) EPA ``F = A + B v + C v^2``: ``C (v + v_wind)|v + v_wind|`` replaces the drag and
    ``A + B |v|`` the rolling resistance (spread over the wheels by normal load). The
    rolling resistance acts as the moment ``M_r,i = r R_x,i tanh(r w_i / 0.05 m/s)`` on
    each wheel (V12; one radius r for rolling and lever): it
    vanishes smoothly at standstill, so no chattering and no creeping.

    **Brakes** (V13)-(V14): capacity ``T_cap,i = brake_pedal * brake_torque_max * split_i + T_brake_i``
    (split: ``brake_front_fraction`` / 2 per front wheel, the rest / 2 per rear wheel; the
    per-wheel command adds to the pedal). Friction with a holding zone (after Karnopp 1985),
    with no discrete mode at all: ``T_b,i = sat(T_hold,i + c_b w_i, T_cap,i)`` where
    ``T_hold = T_s - r F_x - M_r`` is the torque that keeps the wheel from turning and
    ``c_b = J_w * brake_lock_rate``. Within the capacity this gives ``J_w dw/dt = -c_b w``: the
    wheel is held and any residual speed dies out at 2000 1/s (RK4 at 0.5 ms: a monotone decay,
    no overshoot, no sign flip); beyond it the brake slips with ``T_cap`` against the rotation.
    A pure function of (x, u): identical in every RK4 stage, in the co-simulation and in the
    monolithic solve_ivp reference; no chattering (nothing switches), no creeping (the held
    wheel's speed decays to zero, and with it, through the tyre, the car's), and a torque that
    arrives one step late only changes the holding torque. On a grade the car rests on the
    tyre springs (kappa); after a hard stop it rocks back on them once (~0.1 m/s, damped).
    ``P_brake = sum T_b w`` can be slightly negative for a few ms while a wheel is caught.

    **Curves** (V15)-(V16): with path curvature ``rho = 1/R``
    (input ``curvature``, left turn > 0) plus ``yaw_rate / v`` (the yaw-rate input is
    converted with ``max(|v|, 1 m/s)``; |rho| is clamped to 0.2 1/m, R >= 5 m), yaw rate
    ``psi_dot = rho v`` and side-slip ``beta``:
    ``V_X = v cos(beta)``, ``V_Y = v sin(beta)``, ``V_FLX = V_X - psi_dot b_F/2``,
    ``V_FRX = V_X + psi_dot b_F/2`` (rear with b_R), ``V_FY = V_Y + psi_dot l_F``,
    ``V_RY = V_Y - psi_dot l_R``, ``v_i = sqrt(V_iX^2 + V_iY^2) = lambda_i v``. Each tyre
    rolls at its own ``v_i`` (so a differential sees the speed difference), and its force
    acts on the body through its power: ``F_x,i v_i = (lambda_i F_x,i) v``. Lateral tyre
    forces, cornering drag and yaw inertia are not modelled.

    **Energies** (states, and outputs ``energy_*``): traction ``sum T_s w``, drag
    ``F_a v``, rolling ``sum M_r w``, brakes ``sum T_b w``, tyre slip
    ``sum F_x (r w - v_i)`` (includes the elastic energy in the tyre deflection) and
    potential ``m g sin(theta) v``; exactly
    ``d/dt(m v^2/2 + sum J w^2/2) = P_traction - P_drag - P_roll - P_brake - P_slip - P_grade``.

    **Defaults**: a mid-size front-wheel-drive car, NREL FASTSim's 2012 Ford Fusion
    (Brooker et al. 2015; FASTSim ``vehdb/2012_Ford_Fusion.yaml``): mass 1644.27 kg,
    C_d 0.393, A_F 2.12 m^2, f 0.007, r 0.326 m, J_w 0.82 kg m^2, wheelbase 2.72 m, CoG
    height 0.53 m, 59 % of the weight on the front (drive) axle, air density 1.2 kg/m^3.
    Track 1.58 m, brake capacity and split, tyre relaxation length and damping are
    assumptions (stated per parameter). EPA A, B, C: the Fusion's target coefficients
    as used in a FASTSim tuning script (35.55 lbf, 0.2159 lbf/mph, 0.0182 lbf/mph^2).

    **Co-simulation**: the wheels are inertias (output w, take tau). Coupled explicitly
    at h = 1 ms to a half shaft of stiffness k = 10000 N m/rad in the differential:
    omega h = sqrt(k / J_w) h = sqrt(10000 / 0.82) * 1e-3 = 0.11 << 1. The stiff tyre
    dynamics (tyre-spring / wheel mode ~ 35 Hz, slip relaxation up to ~300 1/s, the carcass
    damping on the wheel ~1200 1/s, the brake's holding zone 2000 1/s) stay inside this FMU.
    By default it integrates them with the adapter's ROS2 (``INTEGRATOR``: linearly implicit,
    L-stable, with the stiff Jacobian of ``f_with_jacobian``), whose sub-step follows accuracy
    alone (``MAX_SUBSTEP`` 5 ms; the drive cycles step the car every 10 ms in one ROS2 step: seen
    from the half shafts, a wheel on its tyre is a damped, not a stiff, load). With RK4
    (parameter ``integrator`` = 0) the sub-steps are at most ``substep_limit`` = 2 / |lambda|max,
    from a bound of the fastest eigenvalue at the actual state. Per wheel, the wheel speed and the slip state form a 2x2 block with the
    tyre-damping rate on the wheel ``a = r^2 F_z,max mu d_n / J_w`` (F_z,max: the axle's
    static share plus full load transfer; plus the brake's holding rate where the wheel
    may be held: a brake applied and ``c_b |w|`` below the brake capacity plus the largest
    other torque on the wheel), the slip relaxation rate ``e = (max(|v_i|, |r w|) +
    V_PATCH) / sigma_x`` and the coupling product bounded by ``S = r^2 F_z,max mu B C D /
    (J_w sigma_x) + a e``; its eigenvalues are bounded by ``p + sqrt(p^2 + S')``,
    ``p = (a + e)/2``, ``S' = r^2 F_z,max mu B C D / (J_w sigma_x)``. With the defaults that is
    ~1.1 ms on the road (two sub-steps per 2 ms communication step) and ~0.5 ms while a
    brake can hold a wheel. The bound ignores the body and load-transfer couplings: at the
    states of tests/test_vehicle.py it is within 0.3 % of the numerical Jacobian's largest
    eigenvalue or above it, so |lambda| h <= 2.01 there (checked), inside RK4's stability
    region, whose boundary is at least 2.62 from the origin in every direction of the left
    half-plane (2.78 on the real axis, where these eigenvalues lie).
    """

    #: The FMU adapter's default integrator: 1 = ROS2 with the stiff Jacobian of ``f_with_jacobian``
    #: (``fmu_adapter.integrators``; L-stable: the sub-step follows accuracy, not the stiff tyre modes;
    #: RK4, ``integrator`` 0, takes the ``substep_limit`` above).
    INTEGRATOR = 1
    #: Largest sub-step (the FMU's ``integrator_step`` default).
    MAX_SUBSTEP = 5e-3
    #: No mode attributes (``discrete_update`` only checks): nothing to save to undo a step.
    MODES = ()
    DEFAULT_EXPERIMENT = {"start_time": 0.0, "stop_time": 10.0, "step_size": 1e-3}

    PORTS = tuple(RotationalPort(f"wheel_{k}", "in", "w", f"{k} wheel hub (half shaft)")
                  for k in WHEELS)

    PARAMETERS = (
        # body
        _p("m", 1644.27, "Vehicle mass (FASTSim 2012 Ford Fusion test mass)", q.MASS, 1.0, 1e5),
        _p("wheelbase", 2.72, "Wheelbase L (FASTSim Fusion)", q.LENGTH, 0.3, 30.0),
        _p("l_F", 1.1152, "CoG behind the front axle (FASTSim Fusion: 59 % static load on the front, "
                          "l_F = 0.41 L)", q.LENGTH, 0.0, 30.0),
        _p("h_cg", 0.53, "CoG height (FASTSim Fusion veh_cg_m)", q.LENGTH, 0.0, 5.0),
        _p("track_front", 1.58, "Front track width b_F (assumed, typical mid-size car)", q.LENGTH, 0.3, 5.0),
        _p("track_rear", 1.58, "Rear track width b_R (assumed, typical mid-size car)", q.LENGTH, 0.3, 5.0),
        _p("C_d", 0.393, "Drag coefficient (FASTSim Fusion)", q.DIMENSIONLESS, 0.0, 3.0),
        _p("A_F", 2.12, "Frontal area (FASTSim Fusion); 0 = estimate from the mass, 1.6 + 0.00056 (m - 765)",
           q.AREA, 0.0, 50.0),
        _p("rho_air", 1.2, "Air density (FASTSim's value)", q.DENSITY, 0.0, 2.0),
        _p("v_initial", 0.0, "Initial speed (wheels start rolling at v / r)", q.VELOCITY, -100.0, 100.0),
        _p("grade_profile", "", "Grade over distance 's0:g0, s1:g1, ...' (m : percent), added to input grade",
           None),
        # wheels
        _p("r_w", 0.326, "Wheel (rolling) radius (FASTSim Fusion)", q.LENGTH, 0.05, 2.0),
        _p("J_w", 0.82, "Inertia of each wheel (FASTSim Fusion)", q.INERTIA, 1e-3, 100.0),
        _p("driven_axle", 0, "Driven axle: 0 front, 1 rear, 2 both", None, 0, 2),
        # tyres
        _p("tyre_preset", 0, "Magic-formula preset: 0 custom (mf_B..mf_E), 1 dry, 2 wet, 3 snow, 4 ice",
           None, 0, 4),
        _p("mf_B", 10.0, "Magic formula stiffness factor B (dry tarmac)", q.DIMENSIONLESS, 0.1, 100.0),
        _p("mf_C", 1.9, "Magic formula shape factor C (dry tarmac)", q.DIMENSIONLESS, 0.1, 3.0),
        _p("mf_D", 1.0, "Magic formula peak factor D (dry tarmac)", q.DIMENSIONLESS, 0.0, 1.5),
        _p("mf_E", 0.97, "Magic formula curvature factor E (dry tarmac)", q.DIMENSIONLESS, -10.0, 1.0),
        *(_p(f"mu_{k}", 1.0, f"Road friction scale of the {k} wheel (peak friction = mu * D)",
             q.DIMENSIONLESS, 0.0, 2.0, tunable=True) for k in WHEELS),
        _p("sigma_x", 0.2, "Longitudinal relaxation length (assumed; order of the contact-patch length "
                           "to the radius)", q.LENGTH, 0.05, 5.0),
        _p("tyre_damping", 8000.0, "Tyre carcass damping on the deflection rate, per wheel at static load "
                                   "(assumed; damping ratio ~0.3 of the body on the tyres)",
           q.TRANSLATIONAL_DAMPING, 0.0, 1e5),
        # rolling resistance and road load
        _p("road_load_model", 0, "Rolling resistance: 0 f*F_z, 1 SAE J2452, 2 EPA A + B v + C v^2",
           None, 0, 2),
        _p("f_roll", 0.007, "Rolling resistance coefficient f (FASTSim Fusion)", q.DIMENSIONLESS, 0.0, 0.5),
        _p("surface", 0, "Road surface preset for f: 0 use f_roll, 1 asphalt/concrete, 2 rolled "
                         "gravel, 3 tarred worn gravel, 4 very good dirt road, 5 dirt road, 6 sand",
           None, 0, 6),
        _p("tyre_pressure", 240e3, "Tyre inflation pressure (SAE J2452 model)", q.PRESSURE, 1e4, 1e6),
        _p("j2452_alpha", -0.4, "SAE J2452 pressure exponent alpha (illustrative)", q.DIMENSIONLESS, -3.0, 3.0),
        _p("j2452_beta", 0.9, "SAE J2452 load exponent beta (illustrative)", q.DIMENSIONLESS, 0.1, 2.0),
        _p("j2452_a", 0.1335, "SAE J2452 a (kPa, N, km/h units; with the defaults f = 0.0065 at 0 km/h)",
           q.DIMENSIONLESS, 0.0, 1e3),
        _p("j2452_b", 0.0, "SAE J2452 b [1/(km/h)]", q.DIMENSIONLESS, -1e3, 1e3),
        _p("j2452_c", 3.08e-6, "SAE J2452 c [1/(km/h)^2] (with the defaults f = 0.0080 at 100 km/h)",
           q.DIMENSIONLESS, -1e3, 1e3),
        _p("A_road", _EPA_A, "EPA road-load A (2012 Ford Fusion, 35.55 lbf)", q.FORCE, 0.0, 1e5),
        _p("B_road", _EPA_B, "EPA road-load B (2012 Ford Fusion, 0.2159 lbf/mph)", q.TRANSLATIONAL_DAMPING,
           -1e4, 1e4),
        _p("C_road", _EPA_C, "EPA road-load C (2012 Ford Fusion, 0.0182 lbf/mph^2)", QUADRATIC_DRAG, 0.0, 100.0),
        # brakes
        _p("brake_torque_max", 6000.0, "Total brake torque at full pedal (assumed: ~1.1 g on dry road)",
           q.TORQUE, 0.0, 1e6),
        _p("brake_front_fraction", 0.7, "Fraction of the pedal brake torque on the front axle (assumed)",
           q.DIMENSIONLESS, 0.0, 1.0),
        _p("brake_lock_rate", 2000.0, "Decay rate of a held wheel's residual speed, c_b / J_w (the RK4 "
                                      "sub-step shrinks to 2 / rate while a wheel may be held)", RATE, 10.0, 1e5),
    )

    STATES = (
        State("v", q.VELOCITY, "Longitudinal speed of the body", 0.0, 1e3),
        State("s", q.LENGTH, "Distance travelled"),
        *(State(f"w_{k}", q.ANGULAR_VELOCITY, f"Speed of the {k} wheel", 0.0, 1e5) for k in WHEELS),
        *(State(f"kappa_{k}", q.DIMENSIONLESS, f"Transient slip of the {k} tyre", 0.0, 1e3) for k in WHEELS),
        State("E_traction", q.ENERGY, "Work delivered by the half shafts"),
        State("E_drag", q.ENERGY, "Work against aerodynamic drag"),
        State("E_roll", q.ENERGY, "Energy dissipated by rolling resistance"),
        State("E_brake", q.ENERGY, "Energy dissipated by the brakes"),
        State("E_slip", q.ENERGY, "Energy dissipated in tyre slip (incl. the tyre deflection's elastic energy)"),
        State("E_grade", q.ENERGY, "Potential energy gained on the grade"),
    )

    INPUTS = (
        Input("grade", q.ANGLE, "Road grade angle (uphill > 0), added to grade_profile", 0.0, -0.8, 0.8),
        Input("v_wind", q.VELOCITY, "Wind speed, head wind > 0", 0.0, -60.0, 60.0),
        Input("brake_pedal", q.DIMENSIONLESS, "Brake pedal 0..1 (scales brake_torque_max)", 0.0, 0.0, 1.0),
        *(Input(f"T_brake_{k}", q.TORQUE, f"Brake torque command of the {k} wheel (adds to the pedal)",
                0.0, 0.0, 1e5) for k in WHEELS),
        Input("curvature", CURVATURE, "Path curvature 1/R, left turn > 0", 0.0, -CURVATURE_MAX, CURVATURE_MAX),
        Input("yaw_rate", q.ANGULAR_VELOCITY, "Yaw rate (counter-clockwise > 0), adds rate/v to curvature",
              0.0, -5.0, 5.0),
        Input("beta", q.ANGLE, "Vehicle side-slip angle at the CoG", 0.0, -0.5, 0.5),
    )

    OUTPUTS = (
        Output("speed", q.VELOCITY, "Vehicle speed"),
        Output("acceleration", q.ACCELERATION, "dv/dt", ("grade", "v_wind") + _CURVE),
        Output("distance", q.LENGTH, "Distance travelled"),
        Output("grade_angle", q.ANGLE, "Grade angle in effect (input + profile)", ("grade",)),
        *(Output(f"slip_{k}", q.DIMENSIONLESS, f"Transient slip of the {k} tyre") for k in WHEELS),
        *(Output(f"Fx_{k}", q.FORCE, f"Longitudinal tyre force of the {k} wheel", _LOAD) for k in WHEELS),
        *(Output(f"Fz_{k}", q.FORCE, f"Normal load of the {k} wheel", _LOAD) for k in WHEELS),
        *(Output(f"v_ground_{k}", q.VELOCITY, f"Contact-point speed of the {k} wheel in a curve", _CURVE)
          for k in WHEELS),
        *(Output(f"T_b_{k}", q.TORQUE, f"Brake torque on the {k} wheel (signed, against rotation)",
                 ("brake_pedal", f"T_brake_{k}", f"wheel_{k}.tau") + _LOAD) for k in WHEELS),
        Output("F_drag", q.FORCE, "Aerodynamic drag force", ("v_wind",)),
        Output("F_roll", q.FORCE, "Rolling resistance, sum of M_r / r", _LOAD),
        Output("F_grade", q.FORCE, "Grade force m g sin(theta)", ("grade",)),
        Output("P_traction", q.POWER, "Power delivered by the half shafts", tuple(f"wheel_{k}.tau" for k in WHEELS)),
        Output("P_drag", q.POWER, "Power against drag, F_a v", ("v_wind",)),
        Output("P_roll", q.POWER, "Rolling-resistance power", _LOAD),
        Output("P_brake", q.POWER, "Brake power", ("brake_pedal",) + tuple(f"T_brake_{k}" for k in WHEELS)
               + tuple(f"wheel_{k}.tau" for k in WHEELS) + _LOAD),
        Output("P_slip", q.POWER, "Tyre slip power", _LOAD),
        Output("P_grade", q.POWER, "Power against the grade", ("grade",)),
        Output("kinetic_energy", q.ENERGY, "m v^2/2 + sum J_w w^2/2"),
        Output("energy_traction", q.ENERGY, "Work delivered by the half shafts"),
        Output("energy_drag", q.ENERGY, "Work against drag"),
        Output("energy_roll", q.ENERGY, "Rolling-resistance energy"),
        Output("energy_brake", q.ENERGY, "Brake energy"),
        Output("energy_slip", q.ENERGY, "Tyre slip energy"),
        Output("energy_grade", q.ENERGY, "Potential energy gained"),
    )

    # ----------------------------------------------------------------- set-up
    def setup(self):
        name = type(self).__name__
        if self.l_F > self.wheelbase:
            raise ParameterError(name, "l_F", self.l_F, f"CoG behind the rear axle (wheelbase {self.wheelbase} m)")
        self.l_R = self.wheelbase - self.l_F
        self.area = self.A_F if self.A_F > 0.0 else rl.frontal_area_from_mass(self.m)  # > 0 for m >= 1 kg
        self.k_aero = 0.5 * self.rho_air * self.C_d * self.area
        if self.tyre_preset:
            _, self.B, self.C, self.D, self.E = tyre.MF_PRESETS[self.tyre_preset]
        else:
            self.B, self.C, self.D, self.E = self.mf_B, self.mf_C, self.mf_D, self.mf_E
        self.kappa_peak, self.mf_peak = tyre.peak_of(self.B, self.C, self.D, self.E)
        # standstill bound of the slip state: where the linear tyre (slope B C D) reaches the peak D
        self.kappa_rest = min(self.kappa_peak, 1.0 / (self.B * self.C))
        self.f_eff = rl.surface_coefficient(self.surface) if self.surface else self.f_roll
        self.p_kpa = self.tyre_pressure * 1e-3
        self.driven = _DRIVEN[self.driven_axle]
        self.c_b = self.J_w * self.brake_lock_rate
        fz_nom = self.m * rl.G / 4.0
        self.d_n = self.tyre_damping / fz_nom
        self.profile = self._parse_profile(self.grade_profile)
        self.mu = (self.mu_FL, self.mu_FR, self.mu_RL, self.mu_RR)
        self.h_over_L = self.h_cg / self.wheelbase
        self.m_eq = self.m + 4.0 * self.J_w / self.r_w ** 2
        # bounds for substep_limit: the largest normal load of a wheel (its axle's static share plus
        # the load transfer at the friction peak) and the largest tyre and rolling torques on it
        mg = self.m * rl.G
        transfer = self.h_over_L * max(self.mu) * self.mf_peak
        fz_front = 0.5 * mg * min(1.0, self.l_R / self.wheelbase + transfer)
        fz_rear = 0.5 * mg * min(1.0, self.l_F / self.wheelbase + transfer)
        fz_max = (fz_front, fz_front, fz_rear, fz_rear)
        r2j = self.r_w * self.r_w / self.J_w
        self._tyre_damping_rate = tuple(r2j * fz * self.d_n for fz in fz_max)
        slope = self.B * self.C * self.D               # the magic formula's largest slope, at kappa = 0
        self._tyre_spring_rate2 = tuple(r2j * fz * slope / self.sigma_x for fz in fz_max)
        self._wheel_torque_bound = tuple(self.r_w * fz * (mu * self.mf_peak + 0.1)
                                         for fz, mu in zip(fz_max, self.mu))

    def _parse_profile(self, text):
        text = text.strip()
        if not text:
            return None
        name = type(self).__name__
        points = []
        try:
            for item in text.replace(";", ",").split(","):
                if item.strip():
                    s, g = item.split(":")
                    points.append((float(s), math.atan(float(g) / 100.0)))
        except ValueError:
            raise ParameterError(name, "grade_profile", text, "expected 's0:g0, s1:g1, ...' (m : percent)") from None
        for (s0, _), (s1, _) in zip(points, points[1:]):
            if not s1 > s0:
                raise ParameterError(name, "grade_profile", text, "distances must increase strictly")
        if any(not (math.isfinite(s) and abs(g) < 0.8) for s, g in points):
            raise ParameterError(name, "grade_profile", text, "grades must be finite and below 103 %")
        return points

    def _profile_grade(self, s):
        pts = self.profile
        if pts is None:
            return 0.0
        if s <= pts[0][0]:
            return pts[0][1]
        for (s0, g0), (s1, g1) in zip(pts, pts[1:]):
            if s <= s1:
                return g0 + (g1 - g0) * (s - s0) / (s1 - s0)
        return pts[-1][1]

    def _brake_capacities(self, u):
        """Brake torque capacity of each wheel: the pedal's share by axle plus the wheel's own input."""
        pedal = u["brake_pedal"] * self.brake_torque_max
        front = 0.5 * self.brake_front_fraction * pedal
        rear = 0.5 * (1.0 - self.brake_front_fraction) * pedal
        return (front + u["T_brake_FL"], front + u["T_brake_FR"], rear + u["T_brake_RL"], rear + u["T_brake_RR"])

    def substep_limit(self, t, x, u) -> float:
        """Largest RK4 sub-step: 2 / (a bound of the fastest eigenvalue at this state; class docstring)."""
        v = abs(x[V])
        r = self.r_w
        caps = self._brake_capacities(u)
        taus = (u["wheel_FL.tau"], u["wheel_FR.tau"], u["wheel_RL.tau"], u["wheel_RR.tau"])
        lam_v = self._lambdas(x[V], u)
        worst = 0.0
        for i in range(4):
            w = x[W + i]
            a = self._tyre_damping_rate[i] * self.mu[i]
            if caps[i] > 0.0 and self.c_b * abs(w) <= caps[i] + abs(taus[i]) + self._wheel_torque_bound[i]:
                a += self.brake_lock_rate
            e = (max(lam_v[i] * v, abs(r * w)) + tyre.V_PATCH) / self.sigma_x
            p = 0.5 * (a + e)
            rate = p + math.sqrt(p * p + self._tyre_spring_rate2[i] * self.mu[i])
            if rate > worst:
                worst = rate
        return 2.0 / worst

    def initial_state(self):
        w0 = self.v_initial / self.r_w
        return [self.v_initial, 0.0, w0, w0, w0, w0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]

    # ----------------------------------------------------------------- physics
    def _lambdas(self, v, u):
        """Curve kinematics (V15)-(V16): lambda_i = v_i / v for the four contact points."""
        rho = u["curvature"]
        yaw = u["yaw_rate"]
        if yaw != 0.0:
            rho += yaw / math.copysign(max(abs(v), V_CURVE_MIN), v)
        if rho > CURVATURE_MAX:
            rho = CURVATURE_MAX
        elif rho < -CURVATURE_MAX:
            rho = -CURVATURE_MAX
        beta = u["beta"]
        if rho == 0.0 and beta == 0.0:
            return (1.0, 1.0, 1.0, 1.0)
        cb, sb = math.cos(beta), math.sin(beta)
        hf, hr = 0.5 * rho * self.track_front, 0.5 * rho * self.track_rear
        yf, yr = sb + rho * self.l_F, sb - rho * self.l_R
        return (math.hypot(cb - hf, yf), math.hypot(cb + hf, yf),
                math.hypot(cb - hr, yr), math.hypot(cb + hr, yr))

    def _evaluate(self, x, u, jacobian=False):
        """Everything f and g need, as an :class:`Evaluation` (plain floats: fast); its ``jacobian`` is the
        ``StiffJacobian`` of ``f_with_jacobian`` with ``jacobian``, else only its ``pattern``."""
        v, s = x[V], x[S]
        r = self.r_w
        theta = u["grade"] + (self._profile_grade(s) if self.profile is not None else 0.0)
        sin_t, cos_t = math.sin(theta), math.cos(theta)
        vabs = abs(v)
        lam = self._lambdas(v, u)
        # --- tyres: transient slip (components.tyre.slip_rate, inlined) and force per unit load
        B, C, D, E = self.B, self.C, self.D, self.E
        sigma, dn, mu, peak = self.sigma_x, self.d_n, self.mu, self.mf_peak
        krest = self.kappa_rest
        dk = [0.0] * 4
        phi = [0.0] * 4
        vg = [0.0] * 4
        pattern = 0         # bits 0-3: brake i holds its wheel; bits 4-7: tyre i below its force peak
        if jacobian:        # per wheel: d(rate)/d(w, kappa, v), d(phi)/d(w, kappa, v)
            d_rate_w, d_rate_k, d_rate_v = [0.0] * 4, [0.0] * 4, [0.0] * 4
            d_phi_w, d_phi_k, d_phi_v = [0.0] * 4, [0.0] * 4, [0.0] * 4
        for i in range(4):
            vi = lam[i] * v
            vg[i] = vi
            k = x[KAPPA + i]
            rw = r * x[W + i]
            avi, arw, ak = abs(vi), abs(rw), abs(k)
            exc = 0.0 if ak <= krest else min(1.0, (ak - krest) / (1.0 - krest))
            den = avi if avi > arw else arw
            if exc > 0.0 and avi < tyre.V_SLIDE:
                den += tyre.V_PATCH * exc * (1.0 - avi / tyre.V_SLIDE)
            rate = ((rw - vi) - den * k) / sigma
            dk[i] = rate
            bk = B * k
            p = mu[i] * (D * math.sin(C * math.atan(bk - E * (bk - math.atan(bk))))
                         + dn * sigma * rate * (1.0 - exc))
            fmax = mu[i] * peak
            if p > fmax:
                phi[i] = fmax
            elif p < -fmax:
                phi[i] = -fmax
            else:
                phi[i] = p
                pattern |= 16 << i
            if jacobian:
                # the slip law's partials (the kink of max(|v_i|, |r w|) taken on its active side)
                d_den_w = (r if rw > 0.0 else -r) if arw > avi else 0.0
                d_den_v = 0.0 if arw > avi else (lam[i] if vi > 0.0 else -lam[i])
                d_exc = (1.0 if k > 0.0 else -1.0) / (1.0 - krest) if krest < ak < 1.0 else 0.0
                d_den_k = 0.0
                if avi < tyre.V_SLIDE:      # the patch limiter
                    d_den_k = tyre.V_PATCH * d_exc * (1.0 - avi / tyre.V_SLIDE)
                    d_den_v -= tyre.V_PATCH * exc * (lam[i] if vi > 0.0 else -lam[i]) / tyre.V_SLIDE
                d_rate_w[i] = (r - k * d_den_w) / sigma
                d_rate_k[i] = -(den + k * d_den_k) / sigma
                d_rate_v[i] = -(lam[i] + k * d_den_v) / sigma
                if pattern & (16 << i):
                    phi_arg = bk - E * (bk - math.atan(bk))
                    d_arg = B * (1.0 - E + E / (1.0 + bk * bk))
                    d_mf = D * math.cos(C * math.atan(phi_arg)) * C / (1.0 + phi_arg * phi_arg) * d_arg
                    damp = dn * sigma * (1.0 - exc)
                    d_phi_w[i] = mu[i] * damp * d_rate_w[i]
                    d_phi_k[i] = mu[i] * (d_mf + damp * d_rate_k[i] - dn * sigma * rate * d_exc)
                    d_phi_v[i] = mu[i] * damp * d_rate_v[i]
        # --- normal loads: static split + load transfer, solved with the (load-linear) tyre forces
        n_tot = self.m * rl.G * cos_t
        a_f = 0.5 * (lam[0] * phi[0] + lam[1] * phi[1])
        a_r = 0.5 * (lam[2] * phi[2] + lam[3] * phi[3])
        hl = self.h_over_L
        den = 1.0 + hl * (a_f - a_r)
        if den < 0.1:
            den = 0.1
        fz_front = (n_tot * self.l_R / self.wheelbase - hl * n_tot * a_r) / den
        if fz_front < 0.0:
            fz_front = 0.0
        elif fz_front > n_tot:
            fz_front = n_tot
        fz_axle = 0.5 * fz_front
        fz_rear = 0.5 * (n_tot - fz_front)
        fz = (fz_axle, fz_axle, fz_rear, fz_rear)
        fx = [fz[i] * phi[i] for i in range(4)]
        # --- road load
        model = self.road_load_model
        vw = u["v_wind"]
        if model == 2:
            f_drag = rl.aero_drag(self.C_road, v, vw)
            rr_tot = self.A_road + self.B_road * vabs
            rx = [rr_tot * fz[i] / n_tot for i in range(4)] if n_tot > 0.0 else [0.0] * 4
        else:
            f_drag = rl.aero_drag(self.k_aero, v, vw)
            if model == 0:
                rx = [self.f_eff * fz[i] for i in range(4)]
            else:
                rx = [rl.j2452(self.p_kpa, fz[i], abs(vg[i]) * 3.6, self.j2452_alpha, self.j2452_beta,
                               self.j2452_a, self.j2452_b, self.j2452_c) for i in range(4)]
        f_grade = self.m * rl.G * sin_t
        # --- wheels and brakes
        taus = (u["wheel_FL.tau"] * self.driven[0], u["wheel_FR.tau"] * self.driven[1],
                u["wheel_RL.tau"] * self.driven[2], u["wheel_RR.tau"] * self.driven[3])
        caps = self._brake_capacities(u)
        dw = [0.0] * 4
        tb = [0.0] * 4
        mr = [0.0] * 4
        cb = self.c_b
        p_trac = p_roll = p_brake = p_slip = 0.0
        f_body = 0.0
        blocks = [] if jacobian else None
        hub_diagonal = brake_v = slip_v = 0.0
        trac_row = roll_row = brake_row = slip_row = ()
        for i in range(4):
            w = x[W + i]
            th = math.tanh(r * w / V_ROLL_EPS)
            mr_i = r * rx[i] * th
            mr[i] = mr_i
            t_other = taus[i] - r * fx[i] - mr_i
            cap = caps[i]
            t_b = t_other + cb * w  # holds the wheel (w -> 0 at the rate c_b / J) ...
            if t_b > cap:  # ... up to the capacity: then Coulomb, against the rotation
                t_b = cap
            elif t_b < -cap:
                t_b = -cap
            elif cap > 0.0:
                pattern |= 1 << i
            tb[i] = t_b
            dw[i] = (t_other - t_b) / self.J_w
            slip_speed = r * w - vg[i]
            if jacobian:
                d_mr_w = r * rx[i] * (1.0 - th * th) * r / V_ROLL_EPS
                dfx_w, dfx_k, dfx_v = fz[i] * d_phi_w[i], fz[i] * d_phi_k[i], fz[i] * d_phi_v[i]
                dto_w, dto_k, dto_v = -r * dfx_w - d_mr_w, -r * dfx_k, -r * dfx_v   # of t_other
                iw, ik = W + i, KAPPA + i
                if pattern & (1 << i):          # held: J_w dw/dt = -c_b w, the tyre torque cancels
                    j_ww, j_wk, j_wv = -cb / self.J_w, 0.0, 0.0
                    brake_row += ((iw, t_b + w * (dto_w + cb)), (ik, w * dto_k))
                    brake_v += w * dto_v
                else:
                    j_ww, j_wk, j_wv = dto_w / self.J_w, dto_k / self.J_w, dto_v / self.J_w
                    brake_row += ((iw, t_b),)
                lf = lam[i] / self.m            # d(dv/dt)/d(F_x,i)
                blocks.append(Pair(iw, ik, ((j_ww, j_wk), (d_rate_w[i], d_rate_k[i])),
                                   (j_wv, d_rate_v[i]), (lf * dfx_w, lf * dfx_k)))
                hub_diagonal += lf * dfx_v
                trac_row += ((iw, taus[i]),)
                roll_row += ((iw, mr_i + w * d_mr_w),)
                slip_row += ((iw, r * fx[i] + slip_speed * dfx_w), (ik, slip_speed * dfx_k))
                slip_v += -lam[i] * fx[i] + slip_speed * dfx_v
            p_trac += taus[i] * w
            p_roll += mr_i * w
            p_brake += t_b * w
            p_slip += fx[i] * slip_speed
            f_body += lam[i] * fx[i]
        dv = (f_body - f_drag - f_grade) / self.m
        p_drag = f_drag * v
        p_grade = f_grade * v
        deriv = [dv, v, dw[0], dw[1], dw[2], dw[3], dk[0], dk[1], dk[2], dk[3],
                 p_trac, p_drag, p_roll, p_brake, p_slip, p_grade]    # in the order of STATES
        return Evaluation(deriv, theta, vg, fx, fz, tb, mr, f_drag, f_grade,
                          p_trac, p_drag, p_roll, p_brake, p_slip, p_grade,
                          self._stiff_jacobian(blocks, hub_diagonal, v, vw, f_drag, f_grade,
                                               (trac_row, roll_row, brake_row + ((V, brake_v),),
                                                slip_row + ((V, slip_v),)), pattern) if jacobian else pattern)

    def _stiff_jacobian(self, pairs, hub_diagonal, v, v_wind, f_drag, f_grade, rows, pattern):
        """The ``StiffJacobian`` of ``f_with_jacobian`` from the per-wheel parts ``_evaluate`` found,
        with the energy accumulators' rows (traction, drag, roll, brake, slip, grade power)."""
        k_drag = self.C_road if self.road_load_model == 2 else self.k_aero
        drag_slope = 2.0 * k_drag * abs(v + v_wind)
        hub_diagonal -= drag_slope / self.m
        trac, roll, brake, slip = rows
        drag = ((V, f_drag + drag_slope * v),)
        tails = ((E_TRACTION, trac), (E_DRAG, drag), (E_ROLL, roll), (E_BRAKE, brake), (E_SLIP, slip),
                 (E_GRADE, ((V, f_grade),)))
        return StiffJacobian(tuple(pairs), 0, hub_diagonal, tails, pattern)

    def f(self, t, x, u):
        return self._evaluate(x, u).deriv

    def f_with_jacobian(self, t, x, u, jacobian=True):
        """``(f, StiffJacobian)``: the derivatives and, for the adapter's ROS2
        (``fmu_adapter.integrators``), the stiff part of the Jacobian: per wheel the 2 x 2 block of
        its speed and its tyre's slip state, d(dw_i/dt, dkappa_i/dt)/d(w_i, kappa_i) (the tyre
        spring and carcass damping on the wheel, the slip relaxation, a holding brake's rate
        -c_b / J_w), and each block's coupling with the body speed v (the hub): the carcass damping
        force ``d_n sigma dkappa/dt`` acts on the body and on the wheel alike, so the body takes part
        in the stage matrix (without it ROS2 at 2 ms is 8e-2 m/s off RK4 after 2 s of cruise; with it
        2e-8). Left out: the load transfer's dependence on the tyre forces (it couples the wheels,
        which the arrowhead cannot hold; putting in only each tyre's own share made the cruise error
        1e-4 m/s) and the rolling resistance's dependence on load and speed (slow). The ``pattern``
        bits: which brakes hold their wheel, which tyres are below their force peak.
        ``jacobian=False``: ``(f, pattern)`` only."""
        e = self._evaluate(x, u, jacobian)
        return e.deriv, e.jacobian

    def g(self, t, x, u):
        e = self._evaluate(x, u)
        out = {
            "speed": x[V], "acceleration": e.deriv[V], "distance": x[S], "grade_angle": e.theta,
            "F_drag": e.f_drag, "F_roll": sum(e.roll_moment) / self.r_w, "F_grade": e.f_grade,
            "P_traction": e.p_traction, "P_drag": e.p_drag, "P_roll": e.p_roll, "P_brake": e.p_brake,
            "P_slip": e.p_slip, "P_grade": e.p_grade,
            "kinetic_energy": self.kinetic_energy(x),
            "energy_traction": x[E_TRACTION], "energy_drag": x[E_DRAG], "energy_roll": x[E_ROLL],
            "energy_brake": x[E_BRAKE], "energy_slip": x[E_SLIP], "energy_grade": x[E_GRADE],
        }
        for i, (w, slip, fx, fz, v_ground, t_b) in enumerate(_WHEEL_OUTPUTS):
            out[w] = x[W + i]
            out[slip] = x[KAPPA + i]
            out[fx] = e.fx[i]
            out[fz] = e.fz[i]
            out[v_ground] = e.v_ground[i]
            out[t_b] = e.brake_torque[i]
        return out

    def kinetic_energy(self, x) -> float:
        return 0.5 * self.m * x[V] ** 2 + 0.5 * self.J_w * sum(x[W + i] ** 2 for i in range(4))

    def energy_residual(self, x, x0) -> float:
        """KE(x) - KE(x0) - (traction - drag - roll - brake - slip - grade energy since x0) [J]."""
        work = (x[E_TRACTION] - x0[E_TRACTION]) - sum(x[j] - x0[j] for j in range(E_DRAG, E_GRADE + 1))
        return self.kinetic_energy(x) - self.kinetic_energy(x0) - work

    # ----------------------------------------------------------------- discrete update
    def discrete_update(self, t, x, u):
        """No discrete modes: only refuses a torque on an undriven wheel (a wiring error)."""
        for i, k in enumerate(WHEELS):
            if not self.driven[i]:
                tau = u[f"wheel_{k}.tau"]
                if abs(tau) > UNDRIVEN_TORQUE_TOL:
                    raise ValueError(
                        f"torque wheel_{k}.tau = {tau:g} N.m on an undriven wheel (driven_axle = "
                        f"{self.driven_axle}: {_AXLE_NAMES[self.driven_axle]}); connect the driven "
                        f"wheels or set driven_axle = 2 (both)")
        return x


#: per wheel (FL, FR, RL, RR) the names of its outputs, in the order ``Vehicle.g`` fills them
_WHEEL_OUTPUTS = tuple((f"wheel_{k}.w", f"slip_{k}", f"Fx_{k}", f"Fz_{k}", f"v_ground_{k}", f"T_b_{k}") for k in WHEELS)

#: state indices, from the order of ``Vehicle.STATES`` (never typed by hand)
V, S = state_indices(Vehicle.STATES, "v", "s")
W, KAPPA = state_indices(Vehicle.STATES, "w_FL", "kappa_FL")   # the first of four (FL, FR, RL, RR)
E_TRACTION, E_DRAG, E_ROLL, E_BRAKE, E_SLIP, E_GRADE = state_indices(
    Vehicle.STATES, "E_traction", "E_drag", "E_roll", "E_brake", "E_slip", "E_grade")
