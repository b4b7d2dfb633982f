"""Automatic transmission: gear set with carrier inertia, per-gear efficiency and a shift schedule.

docs/models/transmission.md; the carrier model of Cho & Hedrick (1989). Speed ratio
``w_t = R_gi w_cr`` and the carrier (shaft) equation ``I_cri dw_cr/dt = T_t R_gi - T_s``
(eqs. G1-G2: torque multiplies by the ratio exactly where speed divides by it).
The per-gear carrier inertia is written as two constant inertias,
``I_cri = J_out + J_in R_gi^2`` (``J_in``: turbine, input shaft and the parts
turning with it; ``J_out``: carrier and output shaft), so that kinetic energy
is well defined across a shift. The final drive ``R_d`` (3.08) is the
differential's ring-gear ratio ``a1``, not part of this component.

Ports and causality (an inertia outputs speed, takes torque):

* ``input`` (flow in, outputs ``w`` = turbine/input-shaft speed, takes the
  converter turbine torque ``input.tau``);
* ``output`` (flow out, outputs ``w`` = carrier/output-shaft speed, takes the
  load torque ``output.tau`` that the differential's input shaft returns).

The driving-shaft stiffness (``T_s = K_s (...)``) lives in the
differential (its ``input`` port outputs the shaft torque): the compliance
sits in the FMU with the small inertia (the drive pinion), and the FMU
boundary sees the large transmission inertia ``I_cri`` (omega*h:
docs/design/0002-compliance-next-to-the-small-inertia.md).

Gear selection (input ``gear_select``, a real carrying an integer):
``0`` = D (automatic schedule), ``1..n`` = manual hold of that gear (shifts
directly, obeying the minimum time in gear), ``-1`` = neutral, ``-2`` = R.
A value that is not an integer in ``[-2, n]`` raises ``ValueError`` (the FMU
returns Discard).

Reverse (``gear_select = -2``; output ``gear`` = -1, ``ratio`` =
``-reverse_ratio``): the carrier equation with the negative ratio ``R_R =
-reverse_ratio``, ``w_in = R_R w_out`` (the output turns backwards for a
positive input speed, the input torque drives it backwards), mesh
efficiency ``reverse_efficiency``; the mesh-loss, drag and kinetic-energy
terms are those of a forward gear, so the power balance holds unchanged.
Reverse engages like a gear from neutral (inertia phase only, the on-coming
clutch slipping until ``w_in = R_R w_out``), and leaving it (D, a manual
gear, N) likewise. Reverse inhibit: while the car moves forward faster than
``reverse_inhibit_speed`` (schedule speed, below) the box waits in neutral.

Automatic schedule: throttle input in deg (0..90, like the engine), pedal
fraction ``p = throttle / 90``. The upshift speed k->k+1 and downshift speed
k+1->k are vehicle speeds (km/h) on the "light" list up to ``p = shift_pedal_light``
(default 0) and interpolated linearly in ``p`` from there to the "full" list at p = 1; the vehicle speed is
``w_out / a1_schedule * r_schedule``, or the input ``vehicle_speed`` (see
"Schedule speed source" below). Downshift speeds must lie below the
upshift speeds (hysteresis; checked in ``setup``), and no new shift starts
within ``t_min_gear`` of the end of the previous one (no hunting).

Engine-speed floors (in D; a manual hold ``1..n`` is the driver's choice and
obeys neither). A TCU does not let its schedule lug the engine:

* an upshift k -> k+1, and an engagement from neutral into gear k+1, is refused
  while the input speed it would leave, ``R_(k+1) w_out``, is below
  ``min_input_speed_after_upshift`` (default 800 rpm, a little above the 750 rpm
  idle of the engines here; the lightest default upshift, 1 -> 2 at 20 km/h,
  leaves 1.64 x 3.08 x (20/3.6)/0.326 = 86 rad/s = 822 rpm, so the default
  schedule is never cut);
* with the converter's lock-up commanded (output ``lockup`` > 0: the engine
  turns with the input shaft) in a gear above first, an input speed below
  ``min_input_speed_locked`` (default 750 rpm) starts a (coast) downshift.
  With the converter open the engine is not tied to the input shaft: coasting
  in the default schedule the turbine runs below idle (2nd at the 12 km/h
  2->1 line: 493 rpm) while the converter's fluid torque and the idle governor
  hold the engine at idle, so the floor needs the lock-up. The default lock-up
  OFF speeds (52 / 62 km/h) release the clutch at 1394 / 1212 rpm, so the
  default schedules never reach it; a lock-up forced from outside (a signal on
  ``converter.lockup``) is not seen. The locked floor must lie below the
  upshift floor (checked in ``setup``: otherwise the floors alone would
  hunt); 0 switches a floor off.

Shift (finite time, torque handover, speeds continuous): clutch to clutch.

* Pull (power-on) upshift: *torque phase* - the on-coming clutch (ratio ``R_new``) ramps its
  torque ``C(t) = C2 s(t/t_torque)`` (``s`` smoothstep) while the off-going
  clutch keeps the old ratio locked; it ends when the off-going clutch
  torque reaches zero (or at ``t_torque``). *Inertia phase* - the off-going
  clutch is open, input and output are two inertias coupled by the slipping
  on-coming clutch, ``T_c = C(t) tanh(slip / slip_reg)``; the input speed
  falls to ``R_new w_out``. The TCU controls the on-coming clutch capacity
  ``C`` in closed loop on the slip so that it closes in about ``t_inertia``
  (below, "Inertia-phase control").
* Push (coast) downshift: the same torque phase first. With the throttle
  closed the car drives the input: the slip to the new gear (``w_in - R_new
  w_out``) is negative, and so is the input-side torque the locked old gear
  carries; the on-coming clutch's torque ``C tanh(slip / slip_reg)`` then
  relieves the off-going clutch before the speeds change, as in a pull
  upshift, and the torque at the output changes continuously.
* Pull (power-on) downshift and push upshift, where the power flows against
  the slip (the off-going clutch's torque times the slip <= 0 at the shift
  start; the torque phase would end at once), and engaging from neutral or
  reverse, or into reverse: inertia phase only, the off-going clutch open at
  once, the input speeding up (or slowing) under its own torque and the
  on-coming clutch.
* Lock-up: when the slip the TCU measures (``s`` below, "Inertia-phase
  control") changes sign or falls below ``3 slip_reg`` (where ``tanh`` has
  reached 0.995 of the capacity, so the stiff part of the regularised law is
  never integrated) the clutch locks: a plastic impulse, whose small energy
  loss is added to ``E_loss``. If the slip has not closed after
  ``4 (t_torque + t_inertia)`` the clutch is locked anyway.

Inertia-phase control (``shift_control = 1``, default). Sizing ``C`` once, open
loop, at the shift start (``shift_control = 0``, the open-loop option) lets the
shift drag: behind a torque converter the turbine torque *rises* as the
turbine slows (torque multiplication at a falling speed ratio), the slip
deceleration stalls, and the WOT 1->2 upshift of scenario 1 took 1.8 s for a
0.35 s target. A TCU instead closes the loop on the turbine speed (slip
speed) and re-sizes the on-coming clutch pressure every control period
``t_control``. Default 5 ms: TCU shift-control tasks run every 5-10 ms (the
solenoid current loops below them faster); 70 updates in a 0.35 s inertia
phase. With the slip fed back through the measured output speed over the
whole phase (the controller before the synchronous-speed estimate below),
10 ms was too slow for this driveline: while the clutch slips, the output
side (carrier, drive pinion, differential) is a small inertia on the half
shafts, a ~33 Hz mode; the sample-and-ramp delay of about one period (10 ms:
120 deg at 33 Hz) turned the slip feedback into a negative damper of up to
``0.5 K_p R_new^2`` on the output shaft (in the UDDS co-simulation at 2 ms
the first 1->2 upshift's slip oscillation grew from 10 to 26 rad/s; at 5 ms
it decayed from 4.7 to 0.5 rad/s, as in the monolithic reference).

The controlled slip is the turbine (input) speed against the new gear's
synchronous speed as the TCU knows it, ``s = w_in - R_new w_sync(t)``. In an
upshift, ``w_sync`` is the output speed at the shift start ``t_s``
extrapolated at its rate then (the old gear locked: the whole car's
acceleration), blended into the measured output speed over the last
``END_TAPER`` of the phase:

    w_est = w_out(t_s) + a_out(t_s) (t - t_s)
    w_sync = w_est + b (w_out - w_est),  b = clamp((tau - (1 - f_e)) / f_e, 0, 1)

(``tau = (t - t_i0) / t_inertia``), so the slip closes on the measured speeds.
In a downshift and from neutral ``w_sync = w_out``, the measured output speed
(docs/models/transmission.md, section 4.1, says why). While the measured slip
is at or past zero the clutch's torque would act against the shift: the
command is held at ``clutch_min`` and the integral with it. Why not the
measured output speed throughout an upshift: while the clutch slips, the
output side (carrier, output shaft, ``J_out`` = 0.03 kg m^2) is the lightest
body the clutch acts on; a slip feedback through ``w_out`` makes the clutch a damper
of ``K_p R_new^2`` on it (time constant ``J_out / (K_p R_new^2)``, 2.5 ms
here) and drives the output shaft instead of the turbine wherever the
output's load lags (the drive-shaft torque held over a co-simulation step:
on the Mazda3 HWFET's first 1->2 upshift at the cycles' 20 ms the output
shaft ran from 67 to 124 rad/s, the command fell from 76 to 20 N.m and the
shift ended in a 60 rad/s lock-up jump). TCUs control the turbine speed
towards the target gear's synchronous speed (Volvo's XC90 service
information: shift quality from the speed changes of the input shaft);
the output speed carries the driveline's oscillations, and the car's speed
does not change much in 0.35 s.

At each control instant ``t_k`` (the first ``discrete_update`` at or after
``t_i0 + k t_control``, ``t_i0`` = start of the inertia phase, slip ``s_i0``
there):

* target slip ``s*(tau) = s_i0 p(tau / t_inertia)``: a constant rate
  ``r0 = 1 / (1 - f_e / 2)`` (in units of ``s_i0 / t_inertia``) for the first
  ``1 - f_e`` of the phase, then the rate ramps linearly to 0 at
  ``tau = t_inertia`` (``f_e = END_TAPER = 0.3``; the slip meets zero
  tangentially: the target reaches the lock-up slip ``3 slip_reg`` at about a
  fifth of its full rate, the controlled slip (measured on the WOT 1->2
  bench of tests/test_upshift_control.py) at a third of it, so the output-torque step at lock-up is smaller, the
  "end of shift" smoothing of real TCUs); ``s* = 0`` after ``t_inertia``;
* command ``C_k = ff + K_p e + I`` with the feed-forward ``ff = sgn (tau_in -
  d_in w_in) - sgn J_in (s*(tau_k + t_control) - s*(tau_k)) / t_control`` (the
  torque that, on the input inertia alone, makes the slip follow the target
  over the next period, from the input torque measured now: a TCU's turbine
  torque estimate; in an upshift the target's rate includes the synchronous
  speed's, ``R_new a_out(t_s)``), the error ``e = sgn (s - s*(tau_k))`` (> 0: behind the
  target), ``K_p = J_in / (4 t_control)`` (closed-loop time constant 4
  periods: crossover ``1/(4 t_control)``, the sample-and-ramp delay of about
  one period costs 0.25 rad = 14 deg of phase), and the integral ``I += K_i e
  t_control``, ``K_i = K_p / (16 t_control)`` (zero a factor 4 below the
  crossover; it removes the slip-rate part that the feed-forward leaves out,
  the output side's acceleration ``R_new dw_out/dt``); ``sgn = sign(s_i0)``.
  ``K_p`` and ``K_i`` scale with ``1 / t_control`` (class attributes
  ``KP_PERIODS = 4``, ``KI_PERIODS = 16``; the PI on the integrating plant
  ``J_in`` then has damping ``sqrt(16 / 4) / 2 = 1``);
* ``C_k`` clamped to ``[clutch_min, clutch_capacity]``; the integral stops while
  the command saturates in the direction of the error (anti-windup);
* the capacity ramps linearly from its current value to ``C_k`` over one
  period (the pressure cannot step: hydraulic response), so ``C(t)`` is
  continuous and piecewise linear: ``C = C_a + (C_b - C_a) min(1, (t - t_c0) /
  t_control)`` from the mode attributes ``C_a``, ``C_b``, ``t_c0`` that only
  ``discrete_update`` rebinds. ``f`` and ``g`` stay pure functions of ``(t, x,
  u, modes)``; the monolithic reference restarts at every control instant
  (about 70 restarts per 0.35 s inertia phase).

``T_c = C tanh(slip / slip_reg)`` always drives the slip towards zero (``C >=
0``), so the controller can only hold back less, never drag the slip the wrong
way: in a power-on downshift (input torque larger than the target rate needs)
``C`` sits at ``clutch_min`` and the input flares under its own torque.
The capacity at the start of the inertia phase is the torque phase's current
value (continuous); a shift without torque phase starts from 0.

Losses: mesh loss as power on the torque side, ``T_loss = (1 - eta_i) |R_i T|
tanh(w_out / w_reg)`` at the output for each path carrying input-side torque
``T``; clutch slip power ``T_c * slip``; input drag ``d_in w_in``. Every term
is >= 0, and ``input power = output power + power_loss + d(kinetic_energy)/dt``
holds exactly (the ``E_loss`` state integrates ``power_loss``).

Schedule speed source (parameter ``schedule_speed_source``): ``0`` (default)
= the output-shaft speed converted to a vehicle speed,
``w_out / a1_schedule * r_schedule``, as above; ``1`` = the input
``vehicle_speed`` [m/s], the true vehicle speed as a real TCU reads it from
the ABS wheel-speed sensors / the vehicle bus (connect ``car.speed ->
gearbox.vehicle_speed``). The two differ when the driven wheels do not roll
with the car: behind an open differential the output shaft turns at the
mean of the driven wheels, so a wheel spinning on ice (split-mu launch)
reads as vehicle speed and source 0 upshifts at a standstill. The shift
schedule and the lock-up schedule use the same source, and the output
``vehicle_speed_schedule`` reports the speed they see (the same function
of ``(x, u)``). With source 0 the physics class ignores the input (its
``discrete_update`` checks it for NaN only with source 1; the FMU adapter
rejects any non-finite input with Discard, used or not; an unconnected
input stays at its start value 0). ``vehicle_speed_schedule`` declares ``depends_on =
("vehicle_speed",)``: with source 1 it is direct feedthrough; the
declaration is per class, so with source 0 it is conservative (an
unconnected input adds no edge to the master's step order). ``gear`` and
``lockup`` remain mode outputs without feedthrough: the input is sampled in
``discrete_update`` at the start of each sub-step (held over the
communication step), so a line crossing acts at the latest one
communication step later, as with source 0. ``shift_margin``, the distance
of the schedule speed to the nearer shift line of the gear at the throttle
(0 while a shift runs), tells a master how near the schedule is to a
decision, so that it can step the drive line shorter there (``algorithm:
refine``); it feeds through from ``throttle`` and ``vehicle_speed`` (declared).

Lock-up schedule (TCU function; output ``lockup``, the command 0..1 for the
converter's input ``converter.lockup``, whose clutch capacity is ``lockup *
lockup_capacity``; docs/models/transmission.md section 5):

* the clutch may close only in gears ``>= lockup_min_gear`` (default 3 of 4),
  with the gear set locked (not during a shift, not in neutral) and at least
  ``lockup_delay`` (0.5 s) after the end of the last shift (the turbine speed
  settles before the apply);
* per lockable gear an ON speed and a lower OFF speed (``lockup_on_speeds``,
  ``lockup_off_speeds``, km/h, one value per gear from ``lockup_min_gear`` to
  top): open -> apply when ``v >= on``, applied -> release when ``v <= off``
  (hysteresis: 8 km/h by default, so a speed wandering +-2 km/h around a line
  switches once);
* a throttle limit (kickdown / heavy throttle, the converter's torque
  multiplication is wanted): applied -> release when ``throttle >=
  lockup_throttle_off`` (60 deg, 2/3 pedal); re-apply only once ``throttle <=
  lockup_throttle_on`` (50 deg). Closed throttle keeps the clutch applied (coast
  with the engine braking through the locked clutch, as fuel-cut strategies
  want); there is no brake input, the OFF speed releases it before a stop;
* the command ramps linearly: 0 -> 1 in ``lockup_apply_time`` (0.8 s, a
  controlled apply-pressure ramp; 0.5..1 s is the range of a smooth
  engagement) and 1 -> 0 in ``lockup_release_time`` (0.1 s, the hydraulic
  dump; 0 releases in one step). A shift releases the clutch at its start:
  with ``lockup_release_time <= t_torque`` (checked in ``setup``) the command
  is 0 before the inertia phase of an upshift begins, so the
  clutch-to-clutch inertia phase runs on the converter as designed; a
  downshift (inertia phase only) runs its first ``lockup_release_time`` with
  the clutch fading. The command re-applies after the shift (``lockup_delay``);
* the command is a deterministic function of time since the last switch,
  ``c = clamp(c0 +- (t - t0) / t_ramp, 0, 1)``, from the mode attributes
  ``lu_on`` (target), ``lu_t0`` (switch time), ``lu_c0`` (command at the
  switch, so a reversal mid-ramp is continuous), rebound in
  ``discrete_update`` (never mutated in place). It depends on no input
  directly (``depends_on = ()``): the conditions are sampled at the start of
  each sub-step, so a crossing takes effect at the latest one communication
  step later;
* cold inhibit: an open clutch does not apply while the input
  ``engine_temperature`` is below ``lockup_min_engine_temperature`` (55 C);
  an applied clutch is not released by it. Unconnected, the input reads a warm
  engine (363.15 K) and the inhibit never acts. Automatic transmissions keep
  the converter unlocked until the fluid and the engine coolant are warm
  (usually after 1 to 3 miles of driving, the owner's manual of the Chrysler
  300); 55 C is where the cycles' engines are 2 miles into the FTP-75 from a
  24 C soak (docs/models/transmission.md section 5);
* ``lockup_enable`` (default 1): 0 holds the command at 0 (the converter
  runs on its fluid coupling alone). Scenarios that do not connect
  ``gearbox.lockup`` are not affected by any value of it. With the schedule
  off its lists are not checked (a gearbox with another number of gears
  need not supply them).

Default ON/OFF speeds (stated assumption, not a catalogue value): a
mid-size car's 4-speed automatic locks 3rd above about 60 km/h and 4th
(overdrive) above about 70 km/h at light throttle, unlocking 5..10 km/h lower.
Owners' reports (forum level, no manufacturer table found) put the top-gear
lock-up of such boxes between about 61-68 km/h (38-42 mph) and 84 km/h
(52 mph, a ZF 4HP22). With this gearbox's schedule 3rd is held above 60 km/h
only at part throttle (the light-throttle 3->4 line is at 55 km/h), so in
gentle driving the lock-up is mostly a 4th-gear feature. At 70 km/h in 4th
the engine turns 0.78 x 3.08 x (70/3.6)/0.326 = 143 rad/s = 1370 rpm, well
above the 750 rpm idle for a locked driveline.

Co-simulation note (docs/design/0004-lock-up-damper-in-the-drive-cycles.md): in the drive-cycle chain the engine,
converter, gearbox, differential and car form one strongly connected group
(feedthrough both ways), which the master steps Jacobi-style. With the lock-up
closed, the gearbox input inertia is coupled explicitly to the lock-up spring
and to the drive shaft at the same time. At the converter's lock-up spring
defaults (5000 N m/rad, 30 N m s/rad) and a 2 ms step this is unstable
(linearised spectral radius 1.26 in 3rd, 1.16 in 4th; a 66 Hz stick-slip
limit cycle in the run). A torsional-damper-like 1500 N m/rad with
10 N m s/rad is stable (0.85 for the fast modes). Connect ``gearbox.lockup``
only with such converter parameters, or with a 1 ms step.
"""
from __future__ import annotations

import math

from . import quantities as q
from . import shadow
from .declare import Component, Input, Output, Parameter, ParameterError, RotationalPort, State, state_indices

KMH = 3.6
WARM_ENGINE = 363.15      # K: the engine temperature an unconnected ``engine_temperature`` reads (a warm engine)
RPM = math.pi / 30.0          # rad/s per rpm

# modes of the gear set
LOCKED, TORQUE_PHASE, INERTIA_PHASE, NEUTRAL = "locked", "torque", "inertia", "neutral"
REVERSE = -1              # the gear number of reverse (output ``gear``)
SELECT_NEUTRAL, SELECT_REVERSE = -1, -2   # values of the ``gear_select`` input


def _smoothstep(s: float) -> float:
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return s * s * (3.0 - 2.0 * s)


class AutomaticTransmission(Component):
    """Automatic transmission: a gear set with carrier inertia and per-gear mesh efficiency, a shift schedule,
    clutch-to-clutch shifts and a converter lock-up schedule.

    Eqs. G1-G9 of docs/models/transmission.md.

    Ports ``input`` (flow in, outputs w, takes the turbine torque) and
    ``output`` (flow out, outputs w, takes the differential's shaft torque).
    Gear lists are whitespace/comma separated strings, one value per gear.
    """

    #: Largest RK4 sub-step: locked in a gear or in neutral nothing inside is stiff (the mesh-loss
    #: direction tanh(w_out/w_reg) near standstill at full torque: lambda ~ 800 1/s, lambda h = 1.6);
    #: a slipping shift clutch is: ``substep_limit``.
    MAX_SUBSTEP = 2e-3
    #: Sub-step while a shift clutch slips: its law C tanh(slip/slip_reg) on J_in gives
    #: lambda = C/(slip_reg J_in) up to 800/(0.5 x 0.06) = 2.7e4 1/s; lock-up at 3 slip_reg keeps the
    #: steep part out, and 0.1 ms keeps lambda h <= 2.7 < 2.78 at the worst corner.
    SHIFT_SUBSTEP = 1e-4
    #: Mode attributes (saved by the FMU adapter to undo a failed step).
    MODES = ("gear", "mode", "g_from", "t_shift0", "t_last", "C2", "slip0", "lu_on", "lu_t0", "lu_c0",
             "t_i0", "slip_i0", "C_a", "C_b", "t_c0", "t_next", "integ", "w_out_s0", "a_out_s0")
    #: Fraction of the inertia phase over which the target slip rate ramps down to 0 (smooth lock-up).
    END_TAPER = 0.3
    KP_PERIODS = 4.0
    KI_PERIODS = 16.0
    DEFAULT_EXPERIMENT = {"start_time": 0.0, "stop_time": 10.0, "step_size": 1e-3}

    PORTS = (
        RotationalPort("input", "in", "w", "turbine / input shaft", shadow=True,
                       shadow_depends_on=("output.tau",)),
        RotationalPort("output", "out", "w", "carrier / output shaft to the differential", shadow=True,
                       shadow_depends_on=("input.tau",)),
    )
    INPUTS = (
        Input("throttle", q.THROTTLE_ANGLE, "Throttle angle for the shift schedule (0..90 deg)", 0.0, 0.0, 90.0),
        Input("gear_select", q.DIMENSIONLESS,
              "Selector: 0 = D (automatic), 1..n = manual gear, -1 = neutral, -2 = reverse", 0.0, -2.0, 10.0),
        Input("vehicle_speed", q.VELOCITY,
              "True vehicle speed for the schedules (used when schedule_speed_source = 1)", 0.0),
        Input("engine_temperature", q.TEMPERATURE,
              "Engine temperature for the cold lock-up inhibit (unconnected: a warm engine)", WARM_ENGINE,
              200.0, 500.0),
    )
    PARAMETERS = (
        Parameter("ratios", "2.91 1.64 1.07 0.78", "Gear ratios w_in/w_out, first gear first", None),
        Parameter("efficiencies", "0.95 0.96 0.97 0.97", "Mesh efficiency per gear (torque side)", None),
        Parameter("reverse_ratio", 2.38, "Reverse gear ratio |w_in / w_out| (the output turns backwards)",
                  q.DIMENSIONLESS, 0.1, 20.0),
        Parameter("reverse_efficiency", 0.95, "Mesh efficiency in reverse (torque side)", q.DIMENSIONLESS, 0.5, 1.0),
        Parameter("reverse_inhibit_speed", 5.0 / KMH,
                  "Reverse selected: wait in neutral while the car moves forward faster than this", q.VELOCITY,
                  0.0, 50.0),
        Parameter("J_in", 0.06, "Input-side inertia (turbine, input shaft, drums)", q.INERTIA, 1e-5, 10.0),
        Parameter("J_out", 0.03, "Output-side inertia (carrier, output shaft)", q.INERTIA, 1e-5, 1e3),
        Parameter("d_in", 0.004, "Viscous drag at the input (pump, spin losses)", q.ROTATIONAL_DAMPING, 0.0, 10.0),
        Parameter("w_reg", 0.1, "Regularisation speed of the mesh-loss direction", q.ANGULAR_VELOCITY, 1e-4, 100.0),
        Parameter("upshift_light", "20 35 55", "Upshift speeds k->k+1 at zero throttle [km/h]", None),
        Parameter("upshift_full", "55 95 140", "Upshift speeds k->k+1 at full throttle [km/h]", None),
        Parameter("downshift_light", "12 22 40", "Downshift speeds k+1->k at zero throttle [km/h]", None),
        Parameter("downshift_full", "40 75 115", "Downshift speeds k+1->k at full throttle [km/h]", None),
        Parameter("shift_pedal_light", 0.0, "Pedal fraction up to which the light schedule line applies "
                  "(the schedule interpolates from there to the full line at full pedal)", q.DIMENSIONLESS, 0.0, 0.95),
        Parameter("a1_schedule", 3.08, "Final drive ratio used to turn w_out into vehicle speed", q.DIMENSIONLESS,
                  0.5, 20.0),
        Parameter("r_schedule", 0.326, "Wheel radius used to turn w_out into vehicle speed", q.LENGTH, 0.1, 2.0),
        Parameter("schedule_speed_source", 0,
                  "Speed the shift and lock-up schedules use: 0 = output shaft (w_out / a1 * r), "
                  "1 = input vehicle_speed", None, 0, 1),
        Parameter("t_torque", 0.1, "Torque-phase (handover) duration", q.TIME, 1e-3, 5.0),
        Parameter("t_inertia", 0.35, "Target inertia-phase duration", q.TIME, 1e-3, 5.0),
        Parameter("shift_control", 1,
                  "Inertia-phase clutch control: 1 = closed loop on the slip (TCU), 0 = open loop "
                  "(capacity sized once at the shift start)", None, 0, 1),
        Parameter("t_control", 0.005, "TCU control period of the inertia-phase clutch control", q.TIME,
                  1e-4, 0.1),
        Parameter("t_min_gear", 1.0, "Minimum time in gear between shifts", q.TIME, 0.0, 60.0),
        Parameter("min_input_speed_after_upshift", 800.0 * RPM,
                  "D: no upshift (or engagement) that leaves the input shaft slower than this (0: off)",
                  q.ANGULAR_VELOCITY, 0.0, 1000.0),
        Parameter("min_input_speed_locked", 750.0 * RPM,
                  "D, lock-up commanded, gear > 1: downshift when the input shaft is slower than this (0: off)",
                  q.ANGULAR_VELOCITY, 0.0, 1000.0),
        Parameter("clutch_capacity", 800.0, "Largest shift-clutch torque (input side)", q.TORQUE, 1.0, 1e5),
        Parameter("clutch_min", 20.0, "Smallest shift-clutch torque (input side)", q.TORQUE, 0.1, 1e5),
        Parameter("slip_reg", 0.5, "Clutch slip regularisation (lock-up below 3 slip_reg)", q.ANGULAR_VELOCITY,
                  1e-3, 100.0),
        Parameter("initial_gear", 1, "Gear engaged at start (0 = neutral)", None, 0, 10),
        Parameter("lockup_enable", 1, "Converter lock-up schedule: 1 on, 0 command held at 0", None, 0, 1),
        Parameter("lockup_min_gear", 3, "Lowest gear in which the converter may lock up", None, 1, 10),
        Parameter("lockup_on_speeds", "60 70",
                  "Lock-up ON vehicle speeds [km/h], one per gear from lockup_min_gear to top", None),
        Parameter("lockup_off_speeds", "52 62",
                  "Lock-up OFF vehicle speeds [km/h] (below the ON speeds), one per lockable gear", None),
        Parameter("lockup_throttle_off", 60.0, "Throttle at or above which the lock-up releases (kickdown)",
                  q.THROTTLE_ANGLE, 0.0, 90.0),
        Parameter("lockup_throttle_on", 50.0, "Throttle at or below which the lock-up may re-apply",
                  q.THROTTLE_ANGLE, 0.0, 90.0),
        Parameter("lockup_apply_time", 0.8, "Lock-up command ramp 0 -> 1 (clutch apply)", q.TIME, 1e-3, 10.0),
        Parameter("lockup_release_time", 0.1, "Lock-up command ramp 1 -> 0 (0: release at once)", q.TIME,
                  0.0, 5.0),
        Parameter("lockup_delay", 0.5, "Time after the end of a shift before the lock-up may apply", q.TIME,
                  0.0, 60.0),
        Parameter("lockup_min_engine_temperature", 328.15,
                  "Engine temperature below which the lock-up does not apply (cold inhibit)", q.TEMPERATURE,
                  200.0, 500.0),
    )
    STATES = (
        State("w_in", q.ANGULAR_VELOCITY, "Input-shaft speed", 0.0, 1e5),
        State("w_out", q.ANGULAR_VELOCITY, "Output-shaft speed", 0.0, 1e5),
        State("E_loss", q.ENERGY, "Energy dissipated (mesh, clutch, drag, lock-up)", 0.0, 1e15),
    )
    OUTPUTS = (
        Output("gear", q.DIMENSIONLESS, "Selected gear (target during a shift; 0 = neutral, -1 = reverse)",
               kind="integer"),
        Output("shift_in_progress", q.DIMENSIONLESS, "1 while a shift (or engagement) runs", kind="integer"),
        Output("ratio", q.DIMENSIONLESS, "Nominal ratio of the selected gear (0 in neutral, negative in reverse)"),
        Output("speed_ratio", q.DIMENSIONLESS, "Actual w_in / w_out (nominal ratio near standstill)"),
        Output("input_speed", q.ANGULAR_VELOCITY, "Input-shaft speed"),
        Output("output_speed", q.ANGULAR_VELOCITY, "Output-shaft speed"),
        Output("input_torque", q.TORQUE, "Torque driving the input", depends_on=("input.tau",)),
        Output("output_torque", q.TORQUE, "Load torque at the output", depends_on=("output.tau",)),
        Output("clutch_torque", q.TORQUE, "On-coming shift-clutch torque (input side)"),
        Output("clutch_slip", q.ANGULAR_VELOCITY, "On-coming clutch slip w_in - R_new w_out"),
        Output("power_loss", q.POWER, "Dissipated power (mesh + clutch + drag)", depends_on=("input.tau",)),
        Output("kinetic_energy", q.ENERGY, "Kinetic energy of the gear set"),
        Output("vehicle_speed_schedule", q.VELOCITY, "Vehicle speed seen by the shift and lock-up schedules",
               depends_on=("vehicle_speed",)),
        Output("shift_margin", q.VELOCITY, "Distance of the schedule speed to the nearest shift line of the gear "
               "at the throttle (0 while a shift runs or out of the forward gears)",
               depends_on=("throttle", "vehicle_speed")),
        Output("lockup", q.DIMENSIONLESS, "Converter lock-up clutch command 0..1 (to converter.lockup)"),
    )

    # ------------------------------------------------------------------ setup
    def _floats(self, name, n=None):
        text = getattr(self, name)
        try:
            values = [float(v) for v in text.replace(",", " ").split()]
        except ValueError:
            raise ParameterError(type(self).__name__, name, text, "expected numbers separated by spaces") from None
        if not values or any(not math.isfinite(v) for v in values):
            raise ParameterError(type(self).__name__, name, text, "expected finite numbers")
        if n is not None and len(values) != n:
            raise ParameterError(type(self).__name__, name, text, f"expected {n} values (one per gear or shift)")
        return values

    def setup(self):
        cname = type(self).__name__
        self.R = self._floats("ratios")
        n = self.n_gears = len(self.R)
        if n > 10:
            raise ParameterError(cname, "ratios", self.ratios, "at most 10 gears")
        if any(r <= 0.0 for r in self.R):
            raise ParameterError(cname, "ratios", self.ratios, "ratios must be positive")
        if any(self.R[i + 1] >= self.R[i] for i in range(n - 1)):
            raise ParameterError(cname, "ratios", self.ratios, "ratios must decrease from first to top gear")
        self.eta = self._floats("efficiencies", n)
        if any(not 0.5 <= e <= 1.0 for e in self.eta):
            raise ParameterError(cname, "efficiencies", self.efficiencies, "each efficiency must be in [0.5, 1]")
        # ratio and efficiency by gear number: 1..n forward, REVERSE (0 = neutral has none)
        self.ratio_of = {g: self.R[g - 1] for g in range(1, n + 1)}
        self.ratio_of[REVERSE] = -self.reverse_ratio
        self.eta_of = {g: self.eta[g - 1] for g in range(1, n + 1)}
        self.eta_of[REVERSE] = self.reverse_efficiency
        lists = {}
        for name in ("upshift_light", "upshift_full", "downshift_light", "downshift_full"):
            lists[name] = self._floats(name, n - 1) if n > 1 else []
            values = lists[name]
            if any(v < 0.0 for v in values) or any(values[i + 1] <= values[i] for i in range(len(values) - 1)):
                raise ParameterError(cname, name, getattr(self, name), "speeds must be >= 0 and increase with gear")
        for k in range(n - 1):
            for kind in ("light", "full"):
                up, down = lists["upshift_" + kind][k], lists["downshift_" + kind][k]
                if down >= up:
                    raise ParameterError(cname, "downshift_" + kind, getattr(self, "downshift_" + kind),
                                         f"downshift {k + 2}->{k + 1} at {down} km/h is not below the upshift "
                                         f"{k + 1}->{k + 2} at {up} km/h (no hysteresis)")
        self.up_light, self.up_full = lists["upshift_light"], lists["upshift_full"]
        self.down_light, self.down_full = lists["downshift_light"], lists["downshift_full"]
        if self.initial_gear > n:
            raise ParameterError(cname, "initial_gear", self.initial_gear, f"no such gear (ratios 1..{n})")
        if self.clutch_min > self.clutch_capacity:
            raise ParameterError(cname, "clutch_min", self.clutch_min, "exceeds clutch_capacity")
        if 0.0 < self.min_input_speed_after_upshift <= self.min_input_speed_locked:
            raise ParameterError(cname, "min_input_speed_locked", self.min_input_speed_locked,
                                 f"must lie below min_input_speed_after_upshift = "
                                 f"{self.min_input_speed_after_upshift:g} rad/s (no hysteresis between the floors)")
        self._setup_lockup(cname, n)
        # the inputs discrete_update checks: vehicle_speed only where the schedule reads it
        self._checked_inputs = ("input.tau", "output.tau", "throttle") + (
            ("vehicle_speed",) if self.schedule_speed_source else ())
        # discrete modes (instance attributes: deep-copied by the adapter with the component)
        self.gear = self.initial_gear
        self.mode = LOCKED if self.gear > 0 else NEUTRAL
        self.g_from = self.gear
        self.t_shift0 = 0.0
        self.t_last = -math.inf
        self.C2 = 0.0
        self.slip0 = 0.0
        self.t_i0 = self.slip_i0 = 0.0
        self.C_a = self.C_b = 0.0
        self.t_c0 = self.t_next = 0.0
        self.integ = 0.0
        self.w_out_s0 = self.a_out_s0 = 0.0
        # inertia-phase controller gains (see "Inertia-phase control")
        self.K_p = self.J_in / (self.KP_PERIODS * self.t_control)
        self.K_i = self.K_p / (self.KI_PERIODS * self.t_control)
        self.lu_on = False
        self.lu_t0 = 0.0
        self.lu_c0 = 0.0

    def _setup_lockup(self, cname, n):
        if not self.lockup_enable:          # schedule off: its lists need not match another gear count
            self.lu_on_speed = self.lu_off_speed = []
            return
        if self.lockup_min_gear > n:
            raise ParameterError(cname, "lockup_min_gear", self.lockup_min_gear, f"no such gear (ratios 1..{n})")
        m = n - self.lockup_min_gear + 1
        self.lu_on_speed = self._floats("lockup_on_speeds", m)
        self.lu_off_speed = self._floats("lockup_off_speeds", m)
        if any(v <= 0.0 for v in self.lu_off_speed):
            raise ParameterError(cname, "lockup_off_speeds", self.lockup_off_speeds, "speeds must be > 0")
        for k, (on, off) in enumerate(zip(self.lu_on_speed, self.lu_off_speed)):
            if off >= on:
                raise ParameterError(cname, "lockup_off_speeds", self.lockup_off_speeds,
                                     f"OFF speed {off:g} km/h in gear {k + self.lockup_min_gear} is not below "
                                     f"its ON speed {on:g} km/h (no hysteresis)")
        if self.lockup_throttle_on >= self.lockup_throttle_off:
            raise ParameterError(cname, "lockup_throttle_on", self.lockup_throttle_on,
                                 f"must lie below lockup_throttle_off = {self.lockup_throttle_off:g} deg "
                                 "(no hysteresis)")
        if self.lockup_release_time > self.t_torque:
            raise ParameterError(cname, "lockup_release_time", self.lockup_release_time,
                                 f"exceeds t_torque = {self.t_torque:g} s: the lock-up clutch would still "
                                 "hold in the inertia phase of an upshift")

    # ------------------------------------------------------------------ lock-up schedule
    def lockup_command(self, t: float) -> float:
        """Lock-up command at time t: linear ramp from ``lu_c0`` at ``lu_t0`` towards the target ``lu_on``."""
        dt = t - self.lu_t0
        if dt < 0.0:
            dt = 0.0
        if self.lu_on:
            return min(1.0, self.lu_c0 + dt / self.lockup_apply_time)
        if self.lockup_release_time <= 0.0:
            return 0.0
        return max(0.0, self.lu_c0 - dt / self.lockup_release_time)

    def lockup_wanted(self, t: float, v_kmh: float, throttle: float, engine_temperature: float) -> bool:
        """The schedule's target (with hysteresis on the current target ``lu_on``); a cold engine
        (below ``lockup_min_engine_temperature``) keeps an open clutch open."""
        if not self.lockup_enable or self.mode != LOCKED or self.gear < self.lockup_min_gear:
            return False
        k = self.gear - self.lockup_min_gear
        if self.lu_on:
            return v_kmh > self.lu_off_speed[k] and throttle < self.lockup_throttle_off
        if t - self.t_last < self.lockup_delay or engine_temperature < self.lockup_min_engine_temperature:
            return False
        return v_kmh >= self.lu_on_speed[k] and throttle <= self.lockup_throttle_on

    def _lockup_update(self, t, x, u):
        want = self.lockup_wanted(t, self.schedule_speed_kmh(x, u), u["throttle"], u["engine_temperature"])
        if want != self.lu_on:
            c = self.lockup_command(t)
            self.lu_on, self.lu_t0, self.lu_c0 = want, t, c

    # ------------------------------------------------------------------ schedule
    def _schedule_fraction(self, throttle_deg: float) -> float:
        """Where the throttle lies between the light and the full schedule line: 0 up to the pedal
        fraction ``shift_pedal_light`` (the flat economy part of a real schedule), linear to 1 at full
        pedal."""
        p = min(max(throttle_deg / 90.0, 0.0), 1.0)
        p0 = self.shift_pedal_light
        return 0.0 if p <= p0 else (p - p0) / (1.0 - p0)

    def up_speed(self, k: int, throttle_deg: float) -> float:
        """Upshift speed k -> k+1 [km/h] at the given throttle."""
        s = self._schedule_fraction(throttle_deg)
        return self.up_light[k - 1] + s * (self.up_full[k - 1] - self.up_light[k - 1])

    def down_speed(self, k: int, throttle_deg: float) -> float:
        """Downshift speed k+1 -> k [km/h] at the given throttle."""
        s = self._schedule_fraction(throttle_deg)
        return self.down_light[k - 1] + s * (self.down_full[k - 1] - self.down_light[k - 1])

    def vehicle_speed_kmh(self, w_out: float) -> float:
        """Vehicle speed [km/h] from the output-shaft speed (schedule source 0)."""
        return w_out / self.a1_schedule * self.r_schedule * KMH

    def schedule_speed_kmh(self, x, u) -> float:
        """The speed [km/h] the shift and lock-up schedules see (``schedule_speed_source``)."""
        if self.schedule_speed_source == 1:
            return u["vehicle_speed"] * KMH
        return self.vehicle_speed_kmh(x[_W_OUT])

    def upshift_allowed(self, k: int, w_out: float) -> bool:
        """Upshift k -> k+1 leaves the input at ``R_(k+1) w_out``: not below ``min_input_speed_after_upshift``."""
        return self.R[k] * w_out >= self.min_input_speed_after_upshift

    def lugging(self, t: float, w_in: float) -> bool:
        """Lock-up commanded, gear > 1 and the input below ``min_input_speed_locked``: downshift."""
        return self.gear > 1 and w_in < self.min_input_speed_locked and self.lockup_command(t) > 0.0

    def scheduled_gear(self, v_kmh: float, throttle: float, w_out: float) -> int:
        """Gear to engage from neutral at this speed (the upshift lines and the upshift floor decide)."""
        g = 1
        while g < self.n_gears and v_kmh > self.up_speed(g, throttle) and self.upshift_allowed(g, w_out):
            g += 1
        return g

    # ------------------------------------------------------------------ modes
    def _selector(self, u) -> int:
        value = u["gear_select"]
        if not math.isfinite(value) or abs(value - round(value)) > 1e-6 or not -2 <= round(value) <= self.n_gears:
            raise ValueError(f"{type(self).__name__}: input 'gear_select' = {value!r}: no such gear "
                             f"(0 = automatic, 1..{self.n_gears} = manual gear, -1 = neutral, -2 = reverse)")
        return int(round(value))

    def _start_shift(self, t, x, u, target):
        w_in, w_out = x[_W_IN], x[_W_OUT]
        self.t_shift0 = t
        if target == 0:
            self.g_from, self.gear, self.mode = self.gear, 0, NEUTRAL
            self.t_last = t
            return x
        slip = w_in - self.ratio_of[target] * w_out
        upshift = self.mode == LOCKED and 0 < self.gear < target      # forward upshift: clutch to clutch
        self.w_out_s0 = w_out
        self.a_out_s0 = self._dynamics(t, x, u)[1] if upshift else 0.0
        tau_in = u["input.tau"] - self.d_in * w_in
        sgn = 1.0 if slip >= 0.0 else -1.0
        c2 = self.J_in * abs(slip) / self.t_inertia + sgn * tau_in
        self.C2 = min(max(c2, self.clutch_min), self.clutch_capacity)
        self.slip0 = slip
        self.g_from = self.gear if self.mode == LOCKED else 0
        self.gear = target
        self.mode = TORQUE_PHASE
        if self.g_from <= 0 or target < 0 or self._handover_done(t, x, u):
            # not between two forward gears (from neutral or reverse, into reverse), or the power flows
            # against the slip (a pull downshift, a push upshift): the off-going clutch opens at once
            self._start_inertia(t, x, u, 0.0)
        return x

    def _handover_done(self, t, x, u) -> bool:
        """The torque phase's end: the off-going clutch no longer carries torque in the slip's direction
        (at the shift start: the power flows against the slip), or ``t_torque`` has passed."""
        return t - self.t_shift0 >= self.t_torque or self._offgoing_torque(t, x, u) * self.slip0 <= 0.0

    def _start_inertia(self, t, x, u, c_now):
        """Enter the inertia phase at t with the clutch capacity ``c_now`` (first control update now)."""
        self.mode = INERTIA_PHASE
        self.t_i0 = t
        self.slip_i0 = x[_W_IN] - self.sync_speed(t, x)
        if self.slip_i0 == 0.0:
            self.slip_i0 = self.slip0
        self.C_a = self.C_b = c_now
        self.t_c0 = self.t_next = t
        self.integ = 0.0
        if self.shift_control:
            self._control(t, x, u)

    def slip_target(self, t: float) -> float:
        """Target slip of the inertia phase at time t (see "Inertia-phase control")."""
        tau = (t - self.t_i0) / self.t_inertia
        if tau >= 1.0:
            return 0.0
        fe = self.END_TAPER
        r0 = 1.0 / (1.0 - 0.5 * fe)
        if tau <= 1.0 - fe:
            return self.slip_i0 * (1.0 - r0 * max(tau, 0.0))
        return self.slip_i0 * r0 * (1.0 - tau) ** 2 / (2.0 * fe)

    def sync_speed(self, t: float, x) -> float:
        """The TCU's synchronous speed of the new gear at t (see "Inertia-phase control"): in an upshift
        the new ratio times the output speed at the shift start extrapolated at the output's acceleration
        then, blended into the measured output speed over the phase's end taper; otherwise the new ratio
        times the measured output speed."""
        w_out = x[_W_OUT]
        if 0 < self.g_from < self.gear:                 # an upshift (g_from: the gear locked at its start)
            w_est = self.w_out_s0 + self.a_out_s0 * (t - self.t_shift0)
            fe = self.END_TAPER
            blend = min(max(((t - self.t_i0) / self.t_inertia - (1.0 - fe)) / fe, 0.0), 1.0)
            w_out = w_est + blend * (w_out - w_est)
        return self.ratio_of[self.gear] * w_out

    def _control(self, t, x, u):
        """TCU control instant: new on-coming clutch capacity command (PI on the slip + feed-forward)."""
        w_in = x[_W_IN]
        slip = w_in - self.sync_speed(t, x)
        sgn = 1.0 if self.slip_i0 >= 0.0 else -1.0
        ts = self.t_control
        s_ref = self.slip_target(t)
        rate_ref = (self.slip_target(t + ts) - s_ref) / ts + self.ratio_of[self.gear] * self.a_out_s0
        ff = sgn * (u["input.tau"] - self.d_in * w_in) - sgn * self.J_in * rate_ref
        e = sgn * (slip - s_ref)
        integ = self.integ + self.K_i * e * ts
        raw = ff + self.K_p * e + integ
        c = min(max(raw, self.clutch_min), self.clutch_capacity)
        if (raw > self.clutch_capacity and e > 0.0) or (raw < self.clutch_min and e < 0.0):
            integ = self.integ                        # anti-windup: hold the integral while saturated
        if (w_in - self.ratio_of[self.gear] * x[_W_OUT]) * sgn <= 0.0:
            # the measured slip is at or past zero: the clutch's torque acts against the shift, so
            # the TCU holds it at its minimum and its integral until the slip is back
            c, integ = self.clutch_min, self.integ
        self.C_a = self._capacity(t)
        self.C_b = c
        self.integ = integ
        self.t_c0 = t
        while self.t_next <= t + 1e-12:               # fixed grid t_i0 + k t_control
            self.t_next += ts

    def _lock(self, t, x):
        """Plastic lock-up of the on-coming clutch: momentum-consistent projection; loss into E_loss."""
        R = self.ratio_of[self.gear]
        w_in, w_out, e = x
        w_out_new = (self.J_out * w_out + R * self.J_in * w_in) / (self.J_out + self.J_in * R * R)
        ke_old = 0.5 * (self.J_in * w_in * w_in + self.J_out * w_out * w_out)
        ke_new = 0.5 * (self.J_out + self.J_in * R * R) * w_out_new * w_out_new
        self.mode, self.t_last = LOCKED, t
        return [R * w_out_new, w_out_new, e + max(ke_old - ke_new, 0.0)]

    def discrete_update(self, t, x, u):
        x = self._gear_update(t, x, u)
        self._lockup_update(t, x, u)
        return x

    def shift_margin(self, v: float, thr: float) -> float:
        """Distance [m/s] of the schedule speed ``v`` [km/h] to the nearer of the gear's up- and downshift lines
        at the throttle ``thr`` (output ``shift_margin``): how close the schedule is to a shift. 0 while a shift
        runs and out of the forward gears; with one forward gear (no line) the schedule speed itself."""
        g = self.gear
        if self.mode != LOCKED or g < 1:
            return 0.0
        lines = ([self.up_speed(g, thr) - v] if g < self.n_gears else []) + \
                ([v - self.down_speed(g - 1, thr)] if g > 1 else [])
        return max(min(lines), 0.0) / KMH if lines else abs(v) / KMH

    def _gear_update(self, t, x, u):
        for name in self._checked_inputs:
            if not math.isfinite(u[name]):
                raise ValueError(f"{type(self).__name__}: input '{name}' = {u[name]!r} is not a finite number")
        sel = self._selector(u)
        mode = self.mode
        if mode == TORQUE_PHASE:
            if self._handover_done(t, x, u):
                self._start_inertia(t, x, u, self._capacity(t))
            return x
        if mode == INERTIA_PHASE:
            slip = x[_W_IN] - self.sync_speed(t, x)
            timeout = t - self.t_shift0 > 4.0 * (self.t_torque + self.t_inertia)
            if slip * self.slip0 <= 0.0 or abs(slip) <= 3.0 * self.slip_reg or timeout:
                return self._lock(t, x)
            if self.shift_control and t >= self.t_next - 1e-12:
                self._control(t, x, u)
            return x
        if mode == LOCKED:
            R = self.ratio_of[self.gear]
            if abs(x[_W_IN] - R * x[_W_OUT]) > 1e-9 * (1.0 + abs(x[_W_IN])):     # initial states set inconsistently
                x = list(x)
                x[_W_IN] = R * x[_W_OUT]
        if t - self.t_last < self.t_min_gear and sel != SELECT_NEUTRAL:
            return x
        if sel == SELECT_NEUTRAL:
            return self._start_shift(t, x, u, 0) if mode != NEUTRAL else x
        v = self.schedule_speed_kmh(x, u)
        if sel == SELECT_REVERSE:
            if self.gear == REVERSE:
                return x
            if v > self.reverse_inhibit_speed * KMH:                  # reverse inhibit: wait in neutral
                return self._start_shift(t, x, u, 0) if mode != NEUTRAL else x
            return self._start_shift(t, x, u, REVERSE)
        thr = u["throttle"]
        if mode == NEUTRAL or self.gear == REVERSE:
            target = sel if sel > 0 else self.scheduled_gear(v, thr, x[_W_OUT])
            return self._start_shift(t, x, u, target)
        g = self.gear
        if sel > 0:
            return self._start_shift(t, x, u, sel) if sel != g else x
        if g < self.n_gears and v > self.up_speed(g, thr) and self.upshift_allowed(g, x[_W_OUT]):
            return self._start_shift(t, x, u, g + 1)
        if g > 1 and (v < self.down_speed(g - 1, thr) or self.lugging(t, x[_W_IN])):
            return self._start_shift(t, x, u, g - 1)
        return x

    def substep_limit(self, t, x, u) -> float:
        """Largest stable RK4 sub-step in the current mode (the FMU adapter asks after each discrete update):
        ``SHIFT_SUBSTEP`` while a shift clutch slips; locked in a gear ``2 / lambda`` with lambda the
        stiffest rate there, the input drag and the mesh loss's direction law ``tanh(w_out / w_reg)`` at
        the held torque (``(d_in R^2 + (1 - eta) |R tau| sech^2(w_out / w_reg) / w_reg) / (J_out + J_in
        R^2)``: ~800 1/s at standstill under full torque, nothing once the car rolls, where the
        ``integrator_step`` bounds it); in neutral nothing is stiff."""
        mode = self.mode
        if mode in (TORQUE_PHASE, INERTIA_PHASE):
            return self.SHIFT_SUBSTEP
        if mode != LOCKED:
            return math.inf
        R, eta = self.ratio_of[self.gear], self.eta_of[self.gear]
        th = math.tanh(x[_W_OUT] / self.w_reg)
        torque = abs(R * (u["input.tau"] - self.d_in * x[_W_IN]))
        lam = (self.d_in * R * R + (1.0 - eta) * torque * (1.0 - th * th) / self.w_reg) / (self.J_out + self.J_in * R * R)
        return 2.0 / lam if lam > 0.0 else math.inf

    # ------------------------------------------------------------------ dynamics
    def _capacity(self, t):
        """On-coming clutch capacity at t: torque-phase ramp, or the controller's piecewise-linear command."""
        if self.mode == INERTIA_PHASE and self.shift_control:
            s = (t - self.t_c0) / self.t_control
            return self.C_b if s >= 1.0 else self.C_a + (self.C_b - self.C_a) * max(s, 0.0)
        return self.C2 * _smoothstep((t - self.t_shift0) / self.t_torque)

    def _clutch(self, t, slip):
        return self._capacity(t) * math.tanh(slip / self.slip_reg)

    def _offgoing_torque(self, t, x, u):
        """Input-side torque the locked off-going clutch carries in the torque phase."""
        a_in = self._dynamics(t, x, u)[0]
        w_in = x[_W_IN]
        t_c = self._clutch(t, w_in - self.ratio_of[self.gear] * x[_W_OUT])
        return u["input.tau"] - self.d_in * w_in - t_c - self.J_in * a_in

    def _dynamics(self, t, x, u):
        """(dw_in/dt, dw_out/dt, power_loss, clutch torque, clutch slip)."""
        w_in, w_out = x[_W_IN], x[_W_OUT]
        tau_in, tau_out = u["input.tau"], u["output.tau"]
        drag = self.d_in * w_in
        dirn = math.tanh(w_out / self.w_reg)
        mode = self.mode
        if mode == LOCKED:
            R, eta = self.ratio_of[self.gear], self.eta_of[self.gear]
            t_ml = (1.0 - eta) * abs(R * (tau_in - drag)) * dirn
            a_out = (R * (tau_in - drag) - t_ml - tau_out) / (self.J_out + self.J_in * R * R)
            return R * a_out, a_out, drag * w_in + t_ml * w_out, 0.0, 0.0
        if mode == NEUTRAL:
            return (tau_in - drag) / self.J_in, -tau_out / self.J_out, drag * w_in, 0.0, 0.0
        Rn, eta_n = self.ratio_of[self.gear], self.eta_of[self.gear]
        slip = w_in - Rn * w_out
        t_c = self._clutch(t, slip)
        if mode == TORQUE_PHASE:
            Ro, eta_o = self.ratio_of[self.g_from], self.eta_of[self.g_from]
            t_ml = ((1.0 - eta_o) * abs(Ro * (tau_in - drag - t_c)) + (1.0 - eta_n) * abs(Rn * t_c)) * dirn
            a_out = (Ro * (tau_in - drag) - (Ro - Rn) * t_c - t_ml - tau_out) / (self.J_out + self.J_in * Ro * Ro)
            return Ro * a_out, a_out, drag * w_in + t_c * slip + t_ml * w_out, t_c, slip
        t_ml = (1.0 - eta_n) * abs(Rn * t_c) * dirn
        a_in = (tau_in - drag - t_c) / self.J_in
        a_out = (Rn * t_c - t_ml - tau_out) / self.J_out
        return a_in, a_out, drag * w_in + t_c * slip + t_ml * w_out, t_c, slip

    def f(self, t, x, u):
        a_in, a_out, p_loss, _, _ = self._dynamics(t, x, u)
        return [a_in, a_out, p_loss]

    def kinetic_energy(self, x) -> float:
        return 0.5 * (self.J_in * x[_W_IN] * x[_W_IN] + self.J_out * x[_W_OUT] * x[_W_OUT])

    def g(self, t, x, u):
        w_in, w_out = x[_W_IN], x[_W_OUT]
        rate_in, rate_out, p_loss, t_c, slip = self._dynamics(t, x, u)
        ratio = self.ratio_of[self.gear] if self.gear != 0 else 0.0
        speed_ratio = w_in / w_out if abs(w_out) > 1.0 else ratio
        J_in, a_in = shadow.inertia_port(lambda v: self._dynamics(t, x, v)[0], u, "input.tau", "in", rate_in)
        J_out, a_out = shadow.inertia_port(lambda v: self._dynamics(t, x, v)[1], u, "output.tau", "out", rate_out)
        v_schedule = self.schedule_speed_kmh(x, u)
        return {
            "input.J": J_in, "input.a": a_in, "output.J": J_out, "output.a": a_out,
            "input.w": w_in, "output.w": w_out,
            "gear": int(self.gear), "shift_in_progress": int(self.mode in (TORQUE_PHASE, INERTIA_PHASE)),
            "ratio": ratio, "speed_ratio": speed_ratio,
            "input_speed": w_in, "output_speed": w_out,
            "input_torque": u["input.tau"], "output_torque": u["output.tau"],
            "clutch_torque": t_c, "clutch_slip": slip, "power_loss": p_loss,
            "kinetic_energy": self.kinetic_energy(x),
            "vehicle_speed_schedule": v_schedule / KMH,
            "shift_margin": self.shift_margin(v_schedule, u["throttle"]),
            "lockup": self.lockup_command(t),
        }


#: state indices, from the order of ``AutomaticTransmission.STATES`` (never typed by hand)
_W_IN, _W_OUT = state_indices(AutomaticTransmission.STATES, "w_in", "w_out")
