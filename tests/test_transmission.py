"""Automatic transmission (docs/models/transmission.md).

The transmission runs on a bench stepped like the FMU adapter (1 ms steps, inputs held, RK4 sub-steps,
``discrete_update`` before each sub-step). The vehicle is lumped into ``J_out`` (its inertia reflected to
the gearbox output, m r^2 / a1^2) and a road-load torque at the output; the input gets a turbine-like
torque ``2.5 N.m/deg * throttle - 0.05 w_in``.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from powertrain_cosim.fmu_adapter.integrators import rk4
from fmu_harness import FmuInstance

from powertrain_cosim.components.declare import ParameterError
from powertrain_cosim.components.transmission import WARM_ENGINE, AutomaticTransmission

KMH = 3.6




def run(tr, t_end, throttle, load, gear_select=lambda t: 0.0, x0=None, h=1e-3, torque=None, vehicle_speed=None,
        engine_temperature=lambda t: WARM_ENGINE):
    """Step the transmission; returns rows (t, gear, shifting, v_kmh, w_in, w_out, tau_in, tau_out,
    power_loss, E_in, E_out, E_loss, KE, lockup). Port energies are extra RK4 states (exact balances)."""
    def f_aug(t, x, u):
        return tr.f(t, x[:3], u) + [u["input.tau"] * x[0], u["output.tau"] * x[1]]

    x = list(x0 or tr.initial_state()) + [0.0, 0.0]
    rows = []
    for k in range(int(round(t_end / h)) + 1):
        t = k * h
        thr = throttle(t)
        tau_in = torque(t, x[0]) if torque else 2.5 * thr - 0.05 * x[0]
        u = {"throttle": thr, "gear_select": gear_select(t), "input.tau": tau_in,
             "output.tau": load(t, x[1]), "vehicle_speed": vehicle_speed(t) if vehicle_speed else 0.0,
             "engine_temperature": engine_temperature(t)}
        y = tr.g(t, x[:3], u)
        rows.append((t, y["gear"], y["shift_in_progress"], y["vehicle_speed_schedule"] * KMH, x[0], x[1],
                     u["input.tau"], u["output.tau"], y["power_loss"], x[3], x[4], x[2], y["kinetic_energy"],
                     y["lockup"]))
        if k == int(round(t_end / h)):
            break
        tk = t           # sub-steps as the FMU adapter takes them (fmu_adapter.slave.integrate_step)
        while True:
            x = tr.discrete_update(tk, x[:3], u) + x[3:]
            rest = t + h - tk
            n_sub = max(1, math.ceil(rest / min(tr.MAX_SUBSTEP, tr.substep_limit(tk, x[:3], u)) - 1e-9))
            x = rk4(f_aug, tk, x, u, rest / n_sub)
            if n_sub == 1:
                break
            tk += rest / n_sub
    return np.array(rows)


def vehicle(J_out=5.0):
    return AutomaticTransmission(J_out=J_out)


def road_load(c0=20.0, c2=0.002):
    return lambda t, w: c0 * math.tanh(w / 0.5) + c2 * w * abs(w)


@pytest.fixture(scope="module")
def accel_decel():
    """Accelerate at 20 deg throttle (150 N.m turbine torque) through 1-2-3-4, then release the throttle
    (turbine drag only) and brake with 60 N.m at the output: down through 3-2-1."""
    tr = vehicle()
    t_off = 10.0
    thr = lambda t: 20.0 if t < t_off else 0.0                                      # noqa: E731
    torque = lambda t, w: (150.0 if t < t_off else 0.0) - 0.05 * w                 # noqa: E731
    base = road_load()
    load = lambda t, w: base(t, w) + (60.0 * math.tanh(w / 0.5) if t >= t_off else 0.0)  # noqa: E731
    return tr, run(tr, 24.0, thr, load, torque=torque), t_off


def _changes(rows):
    g = rows[:, 1]
    return [i for i in range(1, len(g)) if g[i] != g[i - 1]]


def test_each_shift_happens_at_its_scheduled_speed(accel_decel):
    tr, rows, t_off = accel_decel
    changes = _changes(rows)
    seq = [(int(rows[i - 1, 1]), int(rows[i, 1])) for i in changes]
    assert seq == [(1, 2), (2, 3), (3, 4), (4, 3), (3, 2), (2, 1)]
    for (g0, g1), i in zip(seq, changes):
        thr = 20.0 if rows[i, 0] < t_off else 0.0
        v_sched = tr.up_speed(g0, thr) if g1 > g0 else tr.down_speed(g1, thr)
        lo, hi = sorted((rows[i - 2, 3], rows[i, 3]))
        # the schedule is checked before every RK4 sub-step, so a shift starts at the first sub-step after
        # the crossing, at the latest at the start of the next 1 ms step (speed change per step < 0.02 km/h
        # here): the line lies within the speeds of the two steps before the gear output changes
        assert lo - 1e-9 <= v_sched <= hi + 1e-9, (g0, g1, lo, v_sched, hi)


def test_shift_margin_is_the_distance_to_the_nearer_shift_line_and_zero_while_shifting():
    """``shift_margin``: in 2nd, the distance of the schedule speed to the nearer of the 2->3 and 2->1 lines
    of the parameters at the sampled throttle (the light lines closed, the full ones at full throttle);
    0 once the speed has crossed a line and the shift runs."""
    tr = AutomaticTransmission(J_out=5.0, initial_gear=2)
    lines = {thr: ([float(v) for v in getattr(tr, f"upshift_{kind}").split()],
                   [float(v) for v in getattr(tr, f"downshift_{kind}").split()]) for thr, kind in ((0.0, "light"),
                                                                                                    (90.0, "full"))}

    def margin(v_kmh, thr):
        w_out = v_kmh / KMH / tr.r_schedule * tr.a1_schedule
        u = {"throttle": thr, "gear_select": 0.0, "input.tau": 0.0, "output.tau": 0.0, "vehicle_speed": 0.0,
             "engine_temperature": WARM_ENGINE}
        x = tr.discrete_update(100.0, [tr.R[1] * w_out, w_out, 0.0], u)
        return tr.g(100.0, x, u)["shift_margin"], tr.g(100.0, x, u)["shift_in_progress"]

    for thr, (up, down) in lines.items():
        for v in (0.3 * down[0] + 0.7 * up[1], 0.5 * (down[0] + up[1]), down[0] + 0.5):
            assert margin(v, thr) == (pytest.approx(min(up[1] - v, v - down[0]) / KMH, rel=1e-12), 0)
    assert margin(lines[0.0][0][1] + 1.0, 0.0) == (0.0, 1)       # above the 2->3 line: upshifting


def test_shift_is_finite_time_with_continuous_speeds(accel_decel):
    tr, rows, t_off = accel_decel
    shifting = rows[:, 2]
    starts = [i for i in range(1, len(shifting)) if shifting[i] and not shifting[i - 1]]
    ends = [i for i in range(1, len(shifting)) if shifting[i - 1] and not shifting[i]]
    assert len(starts) == len(ends) == 6
    for s, e in zip(starts, ends):
        duration = rows[e, 0] - rows[s, 0]
        assert 0.05 < duration < 4 * (tr.t_torque + tr.t_inertia)
    # no jump in speed: the ratio changes by 0.4..1.3 per shift (> 50 rad/s at the input here), the
    # input speed changes by less than 3 rad/s per 1 ms step (inertia-phase slope + lock-up)
    assert np.max(np.abs(np.diff(rows[:, 4]))) < 3.0
    assert np.max(np.abs(np.diff(rows[:, 5]))) < 0.5
    # finished shifts lock the new ratio exactly
    for e in ends:
        g = int(rows[e, 1])
        assert rows[e, 4] == pytest.approx(tr.R[g - 1] * rows[e, 5], rel=1e-9)


def test_power_balance_through_shifts(accel_decel):
    # E_in = E_out + E_loss + dKE over the whole run (six shifts, lock-up impulses included in E_loss).
    # The energies are RK4 states of the same steps: residual ~ round-off, tolerance 1e-9 of E_in.
    tr, rows, t_off = accel_decel
    e_in, e_out, e_loss, ke = rows[-1, 9], rows[-1, 10], rows[-1, 11], rows[-1, 12]
    assert e_in > 1e5
    assert e_in - e_out - e_loss - (ke - rows[0, 12]) == pytest.approx(0.0, abs=1e-9 * e_in)
    assert np.all(rows[:, 8] >= -1e-12)                  # every loss term is non-negative, so their sum too
    assert np.all(np.diff(rows[:, 11]) >= -1e-12)
    # power balance during each shift separately (also within 1e-9 of the energy moved)
    shifting = rows[:, 2]
    for s in [i for i in range(1, len(shifting)) if shifting[i] and not shifting[i - 1]]:
        e = s + int(np.argmax(shifting[s:] == 0))
        d = lambda c: rows[e, c] - rows[s, c]             # noqa: E731
        assert d(9) - d(10) - d(11) - d(12) == pytest.approx(0.0, abs=1e-9 * max(abs(d(9)), 1.0))
        assert d(11) > 0.0                                # the slipping clutch dissipates


def test_hysteresis_no_hunting():
    # Output speed forced to oscillate +-3 km/h around the 1->2 line (20 km/h at zero throttle); the
    # 2->1 line is at 12 km/h: exactly one upshift, no downshift.
    tr = AutomaticTransmission(J_out=1000.0)
    w_of = lambda v: v / KMH / tr.r_schedule * tr.a1_schedule                        # noqa: E731
    w_ref = lambda t: w_of(18.0 + 3.0 * math.sin(2 * math.pi * 0.5 * t))              # noqa: E731
    dw_ref = lambda t: w_of(3.0) * 2 * math.pi * 0.5 * math.cos(2 * math.pi * 0.5 * t)  # noqa: E731
    load = lambda t, w: tr.J_out * (50.0 * (w - w_ref(t)) - dw_ref(t))                # noqa: E731
    x0 = [tr.R[0] * w_ref(0.0), w_ref(0.0), 0.0]
    rows = run(tr, 8.0, lambda t: 0.0, load, x0=x0)
    assert np.max(rows[:, 3]) > 20.5 and np.min(rows[:, 3]) < 15.5      # the speed did cross the line
    assert [(int(rows[i - 1, 1]), int(rows[i, 1])) for i in _changes(rows)] == [(1, 2)]


def test_minimum_time_in_gear():
    # Speed swept through both lines (9..23 km/h at 2 Hz): shifts never closer than t_min_gear.
    tr = AutomaticTransmission(J_out=1000.0, t_min_gear=1.5)
    w_of = lambda v: v / KMH / tr.r_schedule * tr.a1_schedule                        # noqa: E731
    w_ref = lambda t: w_of(16.0 + 7.0 * math.sin(2 * math.pi * 2.0 * t))              # noqa: E731
    dw_ref = lambda t: w_of(7.0) * 2 * math.pi * 2.0 * math.cos(2 * math.pi * 2.0 * t)  # noqa: E731
    load = lambda t, w: tr.J_out * (50.0 * (w - w_ref(t)) - dw_ref(t))                # noqa: E731
    rows = run(tr, 6.0, lambda t: 0.0, load, x0=[tr.R[0] * w_ref(0.0), w_ref(0.0), 0.0])
    shifting = rows[:, 2]
    starts = [rows[i, 0] for i in range(1, len(shifting)) if shifting[i] and not shifting[i - 1]]
    ends = [rows[i, 0] for i in range(1, len(shifting)) if shifting[i - 1] and not shifting[i]]
    assert len(starts) >= 3                                             # it does shift back and forth
    for end, nxt in zip(ends, starts[1:]):
        assert nxt - end >= 1.5 - 1e-3


def test_manual_gear_and_neutral():
    tr = vehicle()
    sel = lambda t: 2.0 if t < 3.0 else -1.0                      # noqa: E731
    rows = run(tr, 4.0, lambda t: 45.0, road_load(), gear_select=sel)
    gears = rows[:, 1]
    assert set(gears[(rows[:, 0] > 0.05) & (rows[:, 0] < 3.0)]) == {2}
    assert gears[-1] == 0
    # in neutral the input runs free: its speed no longer follows the output
    tail = rows[rows[:, 0] > 3.2]
    assert np.max(np.abs(tail[:, 4] - tr.R[1] * tail[:, 5])) > 10.0


def test_bad_gear_select_is_a_clear_error():
    tr = vehicle()
    x = tr.initial_state()
    for bad in (5.0, -3.0, 1.5, math.nan):
        with pytest.raises(ValueError, match="gear_select"):
            tr.discrete_update(0.0, x, {"throttle": 0.0, "gear_select": bad, "input.tau": 0.0, "output.tau": 0.0})


@pytest.mark.parametrize("params, name", [
    (dict(ratios="2.91 3.0 1.07 0.78"), "ratios"),
    (dict(ratios="2.91 x"), "ratios"),
    (dict(efficiencies="0.95 0.96"), "efficiencies"),
    (dict(downshift_full="40 100 115"), "downshift_full"),
    (dict(J_in=-0.1), "J_in"),
    (dict(initial_gear=5), "initial_gear"),
    (dict(lockup_on_speeds="60"), "lockup_on_speeds"),
    (dict(lockup_off_speeds="52 70"), "lockup_off_speeds"),
    (dict(lockup_throttle_on=60.0), "lockup_throttle_on"),
    (dict(lockup_release_time=0.2), "lockup_release_time"),
    (dict(lockup_min_gear=5), "lockup_min_gear"),
    (dict(schedule_speed_source=2), "schedule_speed_source"),
    (dict(schedule_speed_source=-1), "schedule_speed_source"),
    (dict(schedule_speed_source=0.5), "schedule_speed_source"),
    (dict(min_input_speed_locked=900 * math.pi / 30), "min_input_speed_locked"),   # above the 800 rpm upshift floor
])
def test_bad_parameters(params, name):
    with pytest.raises(ParameterError, match=rf"AutomaticTransmission: parameter '{name}'"):
        AutomaticTransmission(**params)


def test_fmu_gear_output_and_discard_on_bad_input(fmu_path):
    from fmpy.fmi1 import FMICallException

    with FmuInstance(fmu_path("AutomaticTransmission"), "gearbox") as fmu:
        for name, value in (("input.tau", 50.0), ("throttle", 30.0), ("gear_select", 0.0)):
            fmu.set(name, value)
        t = 0.0
        for _ in range(100):
            fmu.step(t, 1e-3)
            t += 1e-3
        assert fmu.get_integer("gear") == 1
        w_in, w_out = fmu.get("input.w"), fmu.get("output.w")
        assert w_out > 0 and w_in == pytest.approx(2.91 * w_out, rel=1e-9)
        for name, bad in (("gear_select", 7.0), ("input.tau", float("nan"))):
            fmu.set(name, bad)
            with pytest.raises(FMICallException) as info:
                fmu.step(t, 1e-3)
            assert info.value.status == 2                              # fmi2Discard, not Fatal
            fmu.set(name, 0.0 if name == "gear_select" else 50.0)
        fmu.step(t, 1e-3)                                              # still usable
        assert fmu.get("output.w") > w_out


# ----------------------------------------------------------------------------- converter lock-up schedule
H = 2e-3        # the drive cycles' communication step


def speed_trace(tr, v_of_t, **kw):
    """Run with the output speed forced to follow ``v_of_t`` [km/h] (J_out = 1000 kg m^2 and a stiff tracking
    load: the speed error stays < 0.01 km/h), from a state locked in ``initial_gear``."""
    w_of = lambda v: v / KMH / tr.r_schedule * tr.a1_schedule                        # noqa: E731
    eps = 1e-4
    dv = lambda t: (v_of_t(t + eps) - v_of_t(t - eps)) / (2 * eps)                   # noqa: E731
    load = lambda t, w: tr.J_out * (50.0 * (w - w_of(v_of_t(t))) - w_of(dv(t)))     # noqa: E731
    w0 = w_of(v_of_t(0.0))
    return run(tr, kw.pop("t_end"), load=load, x0=[tr.R[tr.initial_gear - 1] * w0, w0, 0.0], h=H, **kw)


def test_lockup_off_below_on_speed_then_ramps_at_the_apply_rate():
    # 4th gear held in D at closed throttle (4->3 line at 40 km/h): 65 km/h for 2 s (below the 70 km/h ON
    # speed), then 65 -> 75 km/h at 5 km/h/s: ON crossed at t_on = 3 s.
    tr = AutomaticTransmission(J_out=1000.0, initial_gear=4)
    v = lambda t: 65.0 if t < 2.0 else min(65.0 + 5.0 * (t - 2.0), 75.0)              # noqa: E731
    rows = speed_trace(tr, v, t_end=5.0, throttle=lambda t: 0.0)
    t, lu, spd = rows[:, 0], rows[:, 13], rows[:, 3]
    assert set(rows[:, 1]) == {4}
    assert np.all(lu[spd < 70.0 - 0.01] == 0.0)
    # the schedule samples the speed at the start of each step (row k: outputs before the step from t_k), so
    # the ramp starts exactly at the first sampled speed >= 70 km/h, and its first non-zero row is one step on
    t_on = t[np.argmax(lu > 0.0)] - H
    t_cross = t[np.argmax(spd >= 70.0)]
    assert t_on == pytest.approx(t_cross, abs=1e-9) and abs(t_cross - 3.0) < 0.05    # tracking lag < 0.05 s
    ramp = (lu > 0.0) & (lu < 1.0)
    slope = np.diff(lu)[ramp[:-1] & ramp[1:]] / H
    assert slope == pytest.approx(1.0 / tr.lockup_apply_time, rel=1e-9)   # linear in t: round-off only
    t_full = t[np.argmax(lu >= 1.0)]
    assert t_full - t_on == pytest.approx(tr.lockup_apply_time, abs=H + 1e-9)
    assert np.all(lu[t >= t_full] == 1.0)


def test_lockup_hysteresis_no_chatter_with_speed_oscillating_around_the_lines():
    # +-2 km/h at 0.5 Hz around the 4th-gear ON line (70), then around the OFF line (62): exactly one apply
    # and one release (ON/OFF 8 km/h apart), no chatter.
    tr = AutomaticTransmission(J_out=1000.0, initial_gear=4)
    osc = lambda t: 2.0 * math.sin(2 * math.pi * 0.5 * t)                             # noqa: E731
    v = lambda t: 70.0 + osc(t) if t < 6.0 else (70.0 - 4.0 * (t - 6.0) + osc(t) if t < 8.0 else 62.0 + osc(t))  # noqa
    rows = speed_trace(tr, v, t_end=14.0, throttle=lambda t: 0.0)
    spd, lu = rows[:, 3], rows[:, 13]
    assert np.max(spd[:3000]) > 71.9 and np.min(spd[:3000]) < 68.1     # the speed did cross the ON line
    assert np.max(spd[4500:]) > 63.9 and np.min(spd[4500:]) < 60.1     # and later the OFF line
    d = np.sign(np.diff(lu))
    d = d[d != 0]
    edges = int(np.sum(d[1:] != d[:-1]))
    assert d[0] == 1 and edges == 1                    # one rising ramp, then one falling ramp
    assert lu[-1] == 0.0 and np.max(lu) == 1.0


def test_lockup_released_during_a_shift_and_reapplied_after_it():
    # D at 20 deg (pedal 0.22): 3rd locks at 60 km/h, the 3->4 upshift comes at 73.9 km/h; speed 61 -> 80 km/h.
    tr = AutomaticTransmission(J_out=1000.0, initial_gear=3)
    v = lambda t: min(61.0 + 3.0 * t, 80.0)                                            # noqa: E731
    rows = speed_trace(tr, v, t_end=9.0, throttle=lambda t: 20.0)
    t, gear, shifting, lu = rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 13]
    i0 = int(np.argmax(shifting == 1))
    i1 = i0 + int(np.argmax(shifting[i0:] == 0))
    assert gear[i0 - 1] == 3 and gear[i1] == 4
    assert lu[i0 - 1] == 1.0                           # locked in 3rd before the upshift
    # released within lockup_release_time (<= t_torque: open before the inertia phase) and held at 0 to the end
    # of the shift and for lockup_delay after it (one step of sampling slack on each edge)
    t_s, t_e = t[i0] - H, t[i1] - H
    window = (t >= t_s + tr.lockup_release_time + H) & (t <= t_e + tr.lockup_delay)
    assert np.all(lu[window] == 0.0) and np.any(window)
    fall = lu[(t > t_s) & (t < t_s + tr.lockup_release_time)]
    assert np.all(np.diff(fall) <= 0.0)
    # then re-applied in 4th (v > 70) at the apply rate
    t_re = t[i1 + int(np.argmax(lu[i1:] > 0.0))] - H
    assert t_e + tr.lockup_delay - H <= t_re <= t_e + tr.lockup_delay + 2 * H
    assert lu[-1] == 1.0


def test_lockup_releases_above_throttle_limit_with_hysteresis():
    # 4th held manually at 80 km/h: throttle 30 -> 65 deg (>= 60: release) -> 55 (between the limits: stays
    # released) -> 45 (<= 50: re-apply).
    tr = AutomaticTransmission(J_out=1000.0, initial_gear=4)
    thr = lambda t: 30.0 if t < 2.0 else (65.0 if t < 3.0 else (55.0 if t < 5.0 else 45.0))  # noqa: E731
    rows = speed_trace(tr, lambda t: 80.0, t_end=7.0, throttle=thr, gear_select=lambda t: 4.0)
    t, lu = rows[:, 0], rows[:, 13]
    assert set(rows[:, 1]) == {4}
    assert np.all(lu[(t > tr.lockup_apply_time + 2 * H) & (t < 2.0)] == 1.0)     # applied at 30 deg
    assert np.all(lu[(t > 2.0 + tr.lockup_release_time + 2 * H) & (t <= 5.0)] == 0.0)
    assert np.all(lu[(t > 5.0 + tr.lockup_apply_time + 2 * H)] == 1.0)


def test_lockup_disabled_holds_the_command_at_zero():
    tr = AutomaticTransmission(J_out=1000.0, initial_gear=4, lockup_enable=0, lockup_on_speeds="1 2 3")
    rows = speed_trace(tr, lambda t: 90.0, t_end=2.0, throttle=lambda t: 10.0)
    assert np.all(rows[:, 13] == 0.0)


def test_lockup_waits_for_a_warm_engine_and_a_cooling_engine_does_not_release_it():
    # 4th held manually at 80 km/h (above the 70 km/h ON line), light throttle. The engine warms 300 -> 340 K
    # at 10 K/s: the clutch stays open until the sampled temperature reaches lockup_min_engine_temperature
    # (328.15 K, at t = 2.815 s), then applies at the apply rate; the engine cooling back to 300 K from t = 5 s
    # leaves the applied clutch applied (the inhibit only keeps an open clutch open).
    tr = AutomaticTransmission(J_out=1000.0, initial_gear=4)
    temp = lambda t: min(300.0 + 10.0 * t, 340.0) if t < 5.0 else 300.0                  # noqa: E731
    rows = speed_trace(tr, lambda t: 80.0, t_end=7.0, throttle=lambda t: 10.0, gear_select=lambda t: 4.0,
                       engine_temperature=temp)
    t, lu = rows[:, 0], rows[:, 13]
    t_warm = (tr.lockup_min_engine_temperature - 300.0) / 10.0
    assert np.all(lu[t <= t_warm] == 0.0)
    t_on = t[np.argmax(lu > 0.0)] - H                  # the step whose start first sampled a warm engine
    assert t_warm <= t_on <= t_warm + H + 1e-9
    assert np.all(lu[t >= t_on + tr.lockup_apply_time + H] == 1.0)        # applied, and held through t = 5..7 s
    # the same run warm from the start applies at the first step: the inhibit is all that held it
    warm = speed_trace(AutomaticTransmission(J_out=1000.0, initial_gear=4), lambda t: 80.0, t_end=1.0,
                       throttle=lambda t: 10.0, gear_select=lambda t: 4.0)
    assert warm[1, 13] > 0.0


def test_fmu_declares_the_engine_temperature_input_warm_by_default(fmu_path):
    from fmpy import read_model_description

    md = read_model_description(str(fmu_path("AutomaticTransmission")))
    var = {v.name: v for v in md.modelVariables}["engine_temperature"]
    assert (var.causality, var.type, var.unit) == ("input", "Real", "K")
    assert float(var.start) == WARM_ENGINE > AutomaticTransmission().lockup_min_engine_temperature


def test_fmu_lockup_output_declared(fmu_path):
    from fmpy import read_model_description

    md = read_model_description(str(fmu_path("AutomaticTransmission")))
    var = {v.name: v for v in md.modelVariables}["lockup"]
    assert (var.causality, var.type, var.unit) == ("output", "Real", "1")
    assert var.declaredType is not None
    out = {o.variable.name: o for o in md.outputs}["lockup"]
    assert list(out.dependencies) == []                 # no direct feedthrough (depends on time and modes)
    # the schedule-speed input: a Real in m/s, with direct feedthrough to the schedule's speed and margin only
    var = {v.name: v for v in md.modelVariables}["vehicle_speed"]
    assert (var.causality, var.type, var.unit) == ("input", "Real", "m/s")
    outs = {o.variable.name: [d.name for d in o.dependencies] for o in md.outputs}
    assert outs["vehicle_speed_schedule"] == ["vehicle_speed"]
    assert sorted(outs["shift_margin"]) == ["throttle", "vehicle_speed"]
    assert [name for name, deps in outs.items() if "vehicle_speed" in deps] == ["vehicle_speed_schedule",
                                                                               "shift_margin"]



# ----------------------------------------------------------------------------- schedule speed source
def _shifts(rows):
    return [(int(rows[i - 1, 1]), int(rows[i, 1])) for i in _changes(rows)]


@pytest.mark.parametrize("source", [0, 1])
def test_schedule_speed_source_shaft_fast_input_slow(source):
    # Output shaft held at 30 km/h (above the 20 km/h zero-throttle 1->2 line, below the 35 km/h 2->3 line),
    # the vehicle_speed input at 5 km/h (a driven wheel spinning while the car barely moves): source 1 holds
    # 1st gear, source 0 upshifts to 2nd at once (it reads the shaft and ignores the input).
    tr = AutomaticTransmission(J_out=1000.0, schedule_speed_source=source)
    rows = speed_trace(tr, lambda t: 30.0, t_end=3.0, throttle=lambda t: 0.0, vehicle_speed=lambda t: 5.0 / KMH)
    assert np.max(np.abs(rows[:, 5] / tr.a1_schedule * tr.r_schedule * KMH - 30.0)) < 0.05  # shaft tracked
    if source == 1:
        assert _shifts(rows) == [] and set(rows[:, 1]) == {1}
        assert rows[:, 3] == pytest.approx(5.0, abs=1e-12)       # vehicle_speed_schedule reports the input
    else:
        assert _shifts(rows) == [(1, 2)] and rows[0, 2] == 0 and rows[1, 2] == 1   # shift starts at t = 0
        assert rows[:, 3] == pytest.approx(30.0, abs=0.05)       # ... and the shaft speed


@pytest.mark.parametrize("source", [0, 1])
def test_schedule_speed_source_shaft_slow_input_ramps(source):
    # Output shaft held at 10 km/h (between the 12 km/h 2->1 and 20 km/h 1->2 lines at zero throttle), the
    # input ramping 0 -> 30 km/h over 3 s: source 1 upshifts 1->2 when the input crosses 20 km/h (t = 2 s),
    # source 0 never shifts. The upshift floor is off: 2nd at a 10 km/h shaft would leave the input at 411 rpm,
    # below the default 800 rpm floor (test_upshift_refused_while_the_new_gear_would_leave_the_input_below_the_floor).
    tr = AutomaticTransmission(J_out=1000.0, schedule_speed_source=source, min_input_speed_after_upshift=0.0)
    v_in = lambda t: 10.0 * t / KMH                                                  # noqa: E731
    rows = speed_trace(tr, lambda t: 10.0, t_end=3.0, throttle=lambda t: 0.0, vehicle_speed=v_in)
    if source == 0:
        assert _shifts(rows) == [] and set(rows[:, 1]) == {1}
        return
    assert _shifts(rows) == [(1, 2)]
    i = int(np.argmax(rows[:, 2] == 1))
    # the line is sampled at the start of each step: the shift starts at the first step with v >= 20 km/h
    # (0.02 km/h per 2 ms step), i.e. its first shifting row is one step after the crossing
    t_cross = rows[np.argmax(rows[:, 3] > 20.0), 0]
    assert rows[i, 0] - H == pytest.approx(t_cross, abs=1e-9) and abs(t_cross - 2.0) <= H + 1e-9


@pytest.mark.parametrize("source", [0, 1])
def test_lockup_schedule_uses_the_same_speed_source(source):
    # 4th gear held manually, closed throttle. Shaft at 50 km/h (below the 62 km/h OFF line), input at 80 km/h
    # (above the 70 km/h ON line): the lock-up applies with source 1 only.
    tr = AutomaticTransmission(J_out=1000.0, initial_gear=4, schedule_speed_source=source)
    rows = speed_trace(tr, lambda t: 50.0, t_end=2.0, throttle=lambda t: 0.0, gear_select=lambda t: 4.0,
                       vehicle_speed=lambda t: 80.0 / KMH)
    lu = rows[:, 13]
    if source == 1:
        assert lu[-1] == 1.0 and np.all(np.diff(lu) >= 0.0)
    else:
        assert np.all(lu == 0.0)


def test_vehicle_speed_input_nan_is_an_error_only_when_used():
    x = AutomaticTransmission().initial_state()
    u = {"throttle": 0.0, "gear_select": 0.0, "input.tau": 0.0, "output.tau": 0.0, "vehicle_speed": math.nan,
         "engine_temperature": WARM_ENGINE}
    AutomaticTransmission(schedule_speed_source=0).discrete_update(0.0, x, u)       # ignored: no error
    with pytest.raises(ValueError, match="vehicle_speed"):
        AutomaticTransmission(schedule_speed_source=1).discrete_update(0.0, x, u)


# ----------------------------------------------------------------------------- engine-speed floors
RPM = math.pi / 30.0


def test_upshift_refused_while_the_new_gear_would_leave_the_input_below_the_floor():
    # Closed throttle, the car rolling faster, 15 -> 30 km/h at 3 km/h/s. The 1->2 line is at 20 km/h, where 2nd
    # leaves the input at 1.64 x 3.08 x (20/3.6) / 0.326 = 86 rad/s = 822 rpm. With a 900 rpm floor the upshift
    # waits until R2 w_out reaches it (21.9 km/h), and the input then runs at R2 w_out >= 900 rpm.
    floor = 900.0 * RPM
    tr = AutomaticTransmission(J_out=1000.0, min_input_speed_after_upshift=floor)
    rows = speed_trace(tr, lambda t: 15.0 + 3.0 * t, t_end=5.0, throttle=lambda t: 0.0)
    assert _shifts(rows) == [(1, 2)]
    i = int(np.argmax(rows[:, 2] == 1))          # first shifting row: the shift started at the step before it
    # the floor is sampled at the start of each step (as the schedule lines are)
    assert tr.R[1] * rows[i - 1, 5] >= floor > tr.R[1] * rows[i - 2, 5]
    assert rows[i - 1, 3] > 21.5                 # well past the 20 km/h line
    e = i + int(np.argmax(rows[i:, 2] == 0))
    assert rows[e, 4] == pytest.approx(tr.R[1] * rows[e, 5], rel=1e-9) and rows[e, 4] >= floor
    # the default floor (800 rpm) does not cut the default schedule: the same trace shifts at the 20 km/h line
    rows0 = speed_trace(AutomaticTransmission(J_out=1000.0), lambda t: 15.0 + 3.0 * t, t_end=5.0,
                        throttle=lambda t: 0.0)
    i0 = int(np.argmax(rows0[:, 2] == 1))
    assert rows0[i0 - 2, 3] <= 20.0 < rows0[i0 - 1, 3]
    # engaging from neutral obeys the same floor: at 21 km/h 2nd (863 rpm) with the default, 1st with 900 rpm
    w21 = 21.0 / KMH / tr.r_schedule * tr.a1_schedule
    assert AutomaticTransmission().scheduled_gear(21.0, 0.0, w21) == 2
    assert tr.scheduled_gear(21.0, 0.0, w21) == 1


@pytest.mark.parametrize("lockup_enable", [1, 0])
def test_coast_downshift_when_the_locked_input_falls_below_the_floor(lockup_enable):
    # 4th in D, closed throttle, 75 -> 30 km/h at 5 km/h/s. Floors 1000 rpm (locked) and 1100 rpm (upshift); the
    # lock-up OFF speeds lowered to 30 / 35 km/h, so the clutch stays applied below the speed where 4th turns the
    # input at 1000 rpm: 1000 rpm x 0.326 / (0.78 x 3.08) = 51.2 km/h. Locked, the engine turns with the input:
    # the 4->3 comes there, and the locked input never runs below the floor. With the lock-up off the engine is
    # not tied to the input, and the 4->3 comes at the schedule's 40 km/h line (782 rpm).
    floor = 1000.0 * RPM
    tr = AutomaticTransmission(J_out=1000.0, initial_gear=4, lockup_enable=lockup_enable,
                               lockup_off_speeds="30 35", min_input_speed_locked=floor,
                               min_input_speed_after_upshift=1100.0 * RPM)
    rows = speed_trace(tr, lambda t: max(75.0 - 5.0 * t, 30.0), t_end=9.0, throttle=lambda t: 0.0)
    assert _shifts(rows) == [(4, 3)]
    i = int(np.argmax(rows[:, 2] == 1))
    if lockup_enable:
        assert rows[i - 1, 13] > 0.0                              # the lock-up was applied
        assert rows[i - 1, 4] < floor <= rows[i - 2, 4]           # sampled at the step start
        held = (rows[:, 2] == 0) & (rows[:, 13] > 0.0) & (rows[:, 1] > 1)
        # one 2 ms step of deceleration moves the input by 0.02 rad/s
        assert np.all(rows[held, 4] >= floor - 0.05)
    else:
        assert np.all(rows[:, 13] == 0.0)
        assert rows[i - 2, 3] >= tr.down_speed(3, 0.0) > rows[i - 1, 3]
        assert rows[i - 1, 4] < floor                             # the open converter lets the input fall below it


# ----------------------------------------------------------------------------- reverse
def test_reverse_turns_the_output_backwards_and_the_power_balance_holds():
    # N -> R at standstill (turbine at 80 rad/s, the converter's creep torque at idle), then 100 N.m for 2 s; the
    # car lumped into J_out (1700 kg x (0.326 m / 3.08)^2 = 19 kg m^2) with a road load opposing the motion.
    tr = AutomaticTransmission(J_out=19.0, initial_gear=0)
    sel = lambda t: -1.0 if t < 0.1 else -2.0                                          # noqa: E731
    torque = lambda t, w: (30.0 if t < 1.0 else 100.0) - 0.1 * w                      # noqa: E731
    rows = run(tr, 3.0, lambda t: 0.0, road_load(), gear_select=sel, x0=[80.0, 0.0, 0.0], torque=torque)
    t, gear, shifting, w_in, w_out = rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 4], rows[:, 5]
    end = int(np.argmax((t > 0.1) & (shifting == 0) & (gear == -1)))   # reverse engaged and locked
    assert end > 0 and t[end] < 0.1 + 4 * (tr.t_torque + tr.t_inertia)
    locked = slice(end, None)
    assert set(gear[locked]) == {-1}
    # the kinematics of the reverse ratio: a positive input speed turns the output backwards
    assert np.all(w_in[locked] > 0.0) and np.all(w_out[locked] < 0.0)
    assert w_in[locked] == pytest.approx(-tr.reverse_ratio * w_out[locked], rel=1e-9)
    assert np.all(np.diff(w_out[t >= 1.0]) < 0.0)               # 100 N.m at the input: accelerating backwards
    assert tr.g(t[-1], rows[-1, [4, 5, 11]].tolist(), {"throttle": 0.0, "gear_select": -2.0, "vehicle_speed": 0.0,
                "input.tau": rows[-1, 6], "output.tau": rows[-1, 7]})["ratio"] == -tr.reverse_ratio
    # E_in = E_out + E_loss + dKE over the run (engagement clutch, lock-up impulse, mesh and drag): RK4 states of
    # the same steps, round-off only
    e_in, e_out, e_loss, ke = rows[-1, 9], rows[-1, 10], rows[-1, 11], rows[-1, 12]
    assert e_out > 0.0            # the load (torque and speed both negative) takes work from the output
    assert e_in - e_out - e_loss - (ke - rows[0, 12]) == pytest.approx(0.0, abs=1e-9 * abs(e_in))
    assert np.all(rows[:, 8] >= -1e-12)
    # locked in reverse, the mesh dissipates (1 - reverse_efficiency) of the power through it
    # (tanh(w_out / w_reg) = 1 to 1e-12 at |w_out| > 3 rad/s)
    k = -1
    drive = (rows[k, 6] - tr.d_in * w_in[k]) * w_in[k]
    mesh = rows[k, 8] - tr.d_in * w_in[k] ** 2
    assert abs(w_out[k]) > 3.0 and drive > 0.0
    assert mesh / drive == pytest.approx(1.0 - tr.reverse_efficiency, rel=1e-9)


def test_reverse_from_a_locked_forward_gear_engages_without_a_hand_over():
    # R selected in 1st at 3 km/h forward (below the 5 km/h reverse inhibit), the throttle closed, the converter's
    # creep torque on the input: the reverse clutch engages like a garage shift, its inertia phase from the shift's
    # start (a torque phase is a hand-over between two forward gears), and the gearbox ends locked in reverse.
    from test_upshift_control import Probe

    tr = AutomaticTransmission(J_out=19.0, initial_gear=1)
    probe = Probe(tr)
    w0 = 3.0 / KMH / tr.r_schedule * tr.a1_schedule
    sel = lambda t: 0.0 if t < 0.05 else -2.0                                          # noqa: E731
    rows = run(tr, 1.5, lambda t: 0.0, road_load(), gear_select=sel, x0=[tr.R[0] * w0, w0, 0.0],
               torque=lambda t, w: 30.0 - 0.1 * w)
    shifting = rows[:, 2]
    s = int(np.argmax(shifting == 1))
    (t_i0, _), = probe.t_i0
    assert s > 0 and t_i0 == pytest.approx(rows[s - 1, 0], abs=1e-9)
    assert int(rows[-1, 1]) == -1 and shifting[-1] == 0


def test_reverse_waits_in_neutral_until_the_car_is_slow():
    # R selected at 20 km/h forward, the car slowing at 10 km/h/s through standstill: neutral above the 5 km/h
    # reverse inhibit, reverse engaged at the first step at or below it.
    tr = AutomaticTransmission(J_out=1000.0)
    rows = speed_trace(tr, lambda t: 20.0 - 10.0 * t, t_end=3.0, throttle=lambda t: 0.0, gear_select=lambda t: -2.0)
    v, gear = rows[:, 3], rows[:, 1]
    limit = tr.reverse_inhibit_speed * KMH
    assert limit == pytest.approx(5.0)
    i = int(np.argmax(gear == -1))
    assert i > 0 and set(gear[1:i]) == {0}
    assert v[i - 1] <= limit < v[i - 2]                        # sampled at the start of the step before the row
    assert set(gear[i:]) == {-1}
