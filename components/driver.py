"""Speed-tracking driver: follows a target speed with accelerator and brake pedals.

The standard longitudinal driver of drive-cycle simulation (as in ADVISOR,
Wipke et al. 1999, and FASTSim style backward-forward tools; docs/models/driver.md):

* look-ahead: the feed-forward acceleration is the slope of the target
  ahead of the car, ``a_target = (v_ahead - v_target) / t_preview`` where
  ``v_ahead`` is the target ``t_preview`` seconds ahead (input
  ``target_speed_ahead``, a drive cycle read ahead by the master; enable with
  ``use_look_ahead``); without it, the slope of a first-order filter of the
  target (``d v_f/dt = (v_target - v_f) / t_filter``, ``a_target = (v_target - v_f) / t_filter``);
* feed-forward force ``F_ff = m_eq a_target + A + B v + C v^2`` (the road load
  the car must overcome, EPA coastdown coefficients);
* PI feedback on the speed error ``e = v_target - v``:
  ``F = F_ff + m_eq (k_p e + k_i int e dt)``;
* pedals: ``F > 0`` -> accelerator ``F / F_drive_max``, ``F < 0`` -> brake
  ``-F / F_brake_max``, each clipped to 0..1;
* anti-windup by conditional integration: the integral stops growing while
  the pedal it pushes is saturated (fading out over 2 % of the force range
  beyond the saturation, so that f stays continuous);
* stop, hold and launch: a weight ``w = w_t w_v`` says how far the driver is
  in "stopping" mode, ``w_t = clip((v_standstill - v_target) / (v_standstill / 2), 0, 1)``
  (1 once the target is at or below half of ``v_standstill``, 0 from
  ``v_standstill`` up) and ``w_v = clip((v_stop_approach - |v|) / (v_stop_approach -
  v_standstill), 0, 1)`` (1 at or below ``v_standstill``, 0 from ``v_stop_approach``
  up). Then ``accelerator = (1 - w) pedal_acc``, ``brake = max(pedal_brake, w
  hold_brake)`` and ``d int e / dt = (1 - w) e s - w int e / t_filter``: asked to
  stop, the driver is on the brake with at least ``w hold_brake``, which rises to
  ``hold_brake`` as the car slows to ``v_standstill``, so the car comes to rest
  against the torque converter's creep torque, which the road-load feed-forward
  does not know (the P term alone, ``m k_p v``, is smaller than the creep force
  at walking pace); at rest (``w = 1``) the brake is held at ``hold_brake`` and
  the integral bled off, so the car neither creeps nor rolls back; a rising
  target releases the brake between ``v_standstill / 2`` and ``v_standstill``.
  ``w`` is continuous (piecewise linear) in the target and the vehicle speed,
  so ``f`` and the pedals are too.

The accelerator is reported both as a pedal (0..1) and as a throttle-plate
angle (0..90 deg, linear pedal map) for the engine's ``throttle`` input.
"""
from __future__ import annotations

from . import quantities as q
from .declare import Component, Input, Output, Parameter, ParameterError, State, state_indices


#: Fraction of the pedal's force range over which the conditional integration fades out.
WINDUP_BAND = 0.02


def _clip01(value: float) -> float:
    return 0.0 if value < 0.0 else 1.0 if value > 1.0 else value


class Driver(Component):
    """Speed-tracking driver (PI with feed-forward, look-ahead, anti-windup, stop approach and hold)."""

    INPUTS = (
        Input("target_speed", q.VELOCITY, "Speed the driver is asked to follow", 0.0, -1.0, 100.0),
        Input("vehicle_speed", q.VELOCITY, "Measured vehicle speed", 0.0, -100.0, 150.0),
        Input("target_speed_ahead", q.VELOCITY, "Target speed t_preview ahead (used if use_look_ahead)",
              0.0, -1.0, 100.0),
    )
    PARAMETERS = (
        Parameter("mass", 1700.0, "Equivalent mass for the feed-forward (vehicle + rotating parts)",
                  q.MASS, 100.0, 50000.0),
        Parameter("road_load_A", 130.0, "Road-load constant term A", q.FORCE, 0.0, 5000.0),
        Parameter("road_load_B", 1.5, "Road-load linear term B", q.TRANSLATIONAL_DAMPING, 0.0, 200.0),
        Parameter("road_load_C", 0.45, "Road-load quadratic term C", q.QUADRATIC_DRAG, 0.0, 10.0),
        Parameter("F_drive_max", 6000.0, "Tractive force at full accelerator (for pedal scaling)",
                  q.FORCE, 100.0, 1e5),
        Parameter("F_brake_max", 15000.0, "Braking force at full brake pedal", q.FORCE, 100.0, 1e5),
        Parameter("k_p", 1.0, "Proportional gain on speed error [1/s]", q.FREQUENCY, 0.0, 100.0, tunable=True),
        Parameter("k_i", 0.1, "Integral gain on speed error", q.INTEGRAL_GAIN, 0.0, 100.0, tunable=True),
        Parameter("use_look_ahead", False, "Take the feed-forward slope from target_speed_ahead", None),
        Parameter("t_preview", 1.0, "Look-ahead time of target_speed_ahead", q.TIME, 0.05, 10.0),
        Parameter("t_filter", 0.5, "Time constant of the target-slope filter", q.TIME, 0.01, 10.0),
        Parameter("v_standstill", 0.1, "Below this target and vehicle speed the driver holds the brake",
                  q.VELOCITY, 0.01, 5.0),
        Parameter("v_stop_approach", 1.5,
                  "Vehicle speed below which, with the target at standstill, the brake is held at least "
                  "at a floor rising linearly to hold_brake at v_standstill", q.VELOCITY, 0.02, 10.0),
        Parameter("hold_brake", 0.3, "Brake pedal held at standstill", q.DIMENSIONLESS, 0.0, 1.0),
    )
    STATES = (
        State("speed_error_integral", q.LENGTH, "Integral of the speed error"),
        State("target_filtered", q.VELOCITY, "Low-pass filtered target speed"),
    )
    _DEPS = ("target_speed", "vehicle_speed", "target_speed_ahead")
    OUTPUTS = (
        Output("accelerator", q.DIMENSIONLESS, "Accelerator pedal 0..1", _DEPS),
        Output("throttle", q.THROTTLE_ANGLE, "Throttle-plate angle 0..90 deg (linear pedal map)", _DEPS),
        Output("brake", q.DIMENSIONLESS, "Brake pedal 0..1", _DEPS),
        Output("speed_error", q.VELOCITY, "Target minus vehicle speed", _DEPS),
        Output("force_demand", q.FORCE, "Longitudinal force the driver asks for", _DEPS),
    )
    DEFAULT_EXPERIMENT = {"start_time": 0.0, "stop_time": 10.0, "step_size": 1e-2}
    #: Largest RK4 sub-step: the states are an integral and a 0.5 s filter (lambda = 1/t_filter).
    MAX_SUBSTEP = 1e-2

    def setup(self):
        if self.v_stop_approach <= self.v_standstill:
            raise ParameterError(type(self).__name__, "v_stop_approach", self.v_stop_approach,
                                 f"must lie above v_standstill = {self.v_standstill:g} m/s")

    def _stop_weight(self, u) -> float:
        """How far the driver is in stopping mode, 0..1: ``w_t w_v`` (module docstring, "stop, hold and launch")."""
        w_t = _clip01((self.v_standstill - u["target_speed"]) / (0.5 * self.v_standstill))
        if w_t == 0.0:
            return 0.0
        w_v = _clip01((self.v_stop_approach - abs(u["vehicle_speed"])) / (self.v_stop_approach - self.v_standstill))
        return w_t * w_v

    def _demand(self, x, u):
        v, target = u["vehicle_speed"], u["target_speed"]
        if self.use_look_ahead:
            a_target = (u["target_speed_ahead"] - target) / self.t_preview
        else:
            a_target = (target - x[_TARGET_FILTERED]) / self.t_filter
        error = target - v
        road = self.road_load_A + self.road_load_B * v + self.road_load_C * v * abs(v)
        force = self.mass * (a_target + self.k_p * error + self.k_i * x[_ERROR_INTEGRAL]) + road
        return error, force

    def f(self, t, x, u):
        d_filter = (u["target_speed"] - x[_TARGET_FILTERED]) / self.t_filter
        w = self._stop_weight(u)
        error, force = self._demand(x, u)
        # conditional integration, made continuous: the integral fades out over WINDUP_BAND of the
        # pedal's force range beyond the saturated pedal (a hard switch slides along the limit in a
        # chattering mode that a stiff variable-step solver - the monolithic reference - cannot pass)
        if error > 0.0:
            s = (self.F_drive_max * (1.0 + WINDUP_BAND) - force) / (WINDUP_BAND * self.F_drive_max)
        else:
            s = (force + self.F_brake_max * (1.0 + WINDUP_BAND)) / (WINDUP_BAND * self.F_brake_max)
        d_integral = error * (1.0 if s >= 1.0 else (0.0 if s <= 0.0 else s))
        # stopping: the integral is bled off (at rest: reset, so the launch starts from the feed-forward)
        return [(1.0 - w) * d_integral - w * x[_ERROR_INTEGRAL] / self.t_filter, d_filter]

    def g(self, t, x, u):
        error, force = self._demand(x, u)
        w = self._stop_weight(u)
        accel = (1.0 - w) * _clip01(force / self.F_drive_max)
        brake = max(_clip01(-force / self.F_brake_max), w * self.hold_brake)
        return {"accelerator": accel, "throttle": 90.0 * accel, "brake": brake,
                "speed_error": u["target_speed"] - u["vehicle_speed"], "force_demand": force}


#: state indices, from the order of ``Driver.STATES`` (never typed by hand)
_ERROR_INTEGRAL, _TARGET_FILTERED = state_indices(Driver.STATES, "speed_error_integral", "target_filtered")
