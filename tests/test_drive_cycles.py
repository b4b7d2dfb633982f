"""Scenario 9 (docs/powertrain_scenarios.md): drive cycles driven by the Driver - trace error, fuel, energy by sink.

The tests run the first 120 s of UDDS (20 s of idle, then the first hill: 0 -> 50 km/h -> 0 and
part of the next) and the first 90 s of HWFET (up to 75 km/h: the converter locks up in 3rd)
through the master at the scenarios' own 2 ms step.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from powertrain_cosim import cosim
from powertrain_cosim.cosim.energy import MPH, epa_speed_band, litres_per_100km, trace_error
from powertrain_cosim.cosim.signals import read_csv_columns

ROOT = Path(__file__).resolve().parents[1]
UDDS = ROOT / "scenarios" / "cycles" / "udds.csv"


def test_epa_band_is_two_mph_around_the_trace_within_one_second():
    t = np.arange(0.0, 20.0, 1.0)
    v = np.where(t < 10, t, 10.0)                     # a ramp at 1 m/s^2, then constant
    times = np.array([5.0, 5.5, 15.0])
    lo, hi = epa_speed_band(t, v, times)
    # at 5 s the trace within 1 s spans 4..6 m/s; at 15 s it is flat
    assert lo == pytest.approx([4.0 - 2 * MPH, 4.5 - 2 * MPH, 10.0 - 2 * MPH])
    assert hi == pytest.approx([6.0 + 2 * MPH, 6.5 + 2 * MPH, 10.0 + 2 * MPH])
    # a car 0.8 s late on the ramp is inside the band, 2 s late plus 1 mph is outside
    late = np.interp(t[:-1] + 0.5 - 0.8, t, v)
    assert trace_error(t[:-1] + 0.5, late, t, v).band_violations == 0
    later = np.interp(t[:-1] + 0.5 - 2.0, t, v) - MPH
    assert trace_error(t[:-1] + 0.5, later, t, v).band_violations > 0


def test_litres_per_100km():
    assert litres_per_100km(0.745, 10e3) == pytest.approx(10.0)   # 1 L over 10 km


@pytest.fixture(scope="module")
def udds120():
    sc = cosim.load_scenario(ROOT / "scenarios" / "udds.yaml")
    sc.stop_time = 120.0
    return cosim.run(sc, None)


@pytest.mark.slow
def test_udds_first_120_s_tracks_the_trace_within_the_epa_tolerance(udds120):
    res = udds120.result
    ct, cv = read_csv_columns(UDDS, "cycSecs", "cycMps")
    err = trace_error(res["time"], res["car.speed"], ct, cv)
    # EPA: within 2 mph of the trace within 1 s, everywhere (measured: worst sample 0.45 m/s inside)
    assert err.band_violations == 0, err
    # the driver's lag (filtered target slope; the look-ahead is off: docs/powertrain_scenarios.md) gives
    # 0.19 m/s RMS, 0.64 m/s max (measured)
    assert err.rms < 0.3 and err.max < 2 * MPH
    # it followed the whole hill: 0 -> 50 km/h (31.3 mph at 79 s in the cycle)
    assert res["car.speed"].max() == pytest.approx(max(cv[:121]), abs=0.5)
    assert res["car.distance"][-1] == pytest.approx(np.trapezoid(cv[:121], ct[:121]), rel=0.02)


@pytest.mark.slow
def test_udds_first_120_s_fuel_and_energy_by_sink_are_plausible(udds120):
    res, acc = udds120.result, udds120.energy
    fuel, dist = res["engine.fuel_mass_used"][-1], res["car.distance"][-1]
    l100 = litres_per_100km(fuel, dist)
    # Band 8..20 L/100 km (measured 13.7): a 3.8 L V6 with a 4-speed automatic, no lock-up below 60 km/h, in city
    # driving; mid-size V6 sedans of this class are certified at ~20-26 mpg on the (unadjusted)
    # city test = 9-12 L/100 km over the whole UDDS, and this stretch is idle-heavy (20 s of idle
    # at ~0.33 g/s, 17 % of its time, for 1.06 km) and has no lock-up: higher, but not twice.
    assert 8.0 < l100 < 20.0
    # idle fuel flow of a warm 3.8 L V6: 0.2..0.5 g/s (1..2 L/h)
    idle = res["engine.fuel_mass_used"][res["time"] <= 19.0]
    assert 0.2e-3 < (idle[-1] - idle[0]) / 19.0 < 0.5e-3
    cats = acc.by_category()
    for sink in ("drag", "rolling", "brakes", "driveline", "engine friction"):
        assert cats[sink] > 0.0, sink
    # urban driving at < 50 km/h: rolling resistance beats drag; the brakes take part of what the
    # half shafts delivered (measured 111 kJ of 412 kJ)
    assert cats["rolling"] > cats["drag"]
    delivered = sum(b.energy_downstream for b in udds120.bonds if b.name.startswith("diff."))
    assert 0.1 * delivered < cats["brakes"] < 0.6 * delivered
    # the books close (measured 2.7e-5 of the turnover)
    assert abs(acc.relative_closure) < 3e-4


@pytest.mark.slow
def test_hwfet_lock_up_engages_by_the_schedule_and_the_books_still_close():
    """The gearbox's schedule locks the converter in 3rd above 60 km/h; through the lock-up clutch's
    torsional damper (1500 N.m/rad, udds.yaml) the chain stays stable with the drive line at 20 ms in
    shadow-inertia coupling (the explicit coupling needed 2 ms; at 10 ms without the sweep of the
    compliances the locked damper and the drive shaft fell into a growing oscillation at 48 s and the
    books missed by 0.12 of the turnover)."""
    sc = cosim.load_scenario(ROOT / "scenarios" / "hwfet.yaml")
    sc.stop_time = 90.0
    run = cosim.run(sc, None)
    r = run.result
    locked = r["gearbox.lockup"] >= 1.0
    assert locked.sum() * 0.1 > 20.0  # locked for more than 20 s (100 ms samples; measured ~38 s)
    v_kmh = r["car.speed"][locked] * 3.6
    assert v_kmh.min() > 52.0  # never locked below the 3rd-gear OFF speed
    assert set(r["gearbox.gear"][locked]) <= {3.0, 4.0}
    # locked: no slip across the converter beyond the damper's twist rate (measured |1 - SR| < 3.2e-4)
    assert np.abs(1.0 - r["converter.speed_ratio"][locked]).max() < 5e-3
    assert not (r["gearbox.lockup"][r["time"] < 20.0] > 0.0).any()  # 2nd gear, below 60 km/h: open
    # the books close as on the open converter (measured -2.0e-5)
    assert abs(run.energy.relative_closure) < 3e-4


@pytest.mark.slow
def test_udds_first_60_s_agrees_with_the_monolithic_reference():
    """The shipped cycle configuration (10 ms base step, the drive line at 20 ms in shadow-inertia
    coupling) against the monolithic reference (all states in one Radau solve, which evaluates the
    driver continuously): 0.5 % of the peak on the speed, and the same 0.5 % on the fuel
    (measured: 0.020 m/s = 0.19 % of the peak; fuel -0.024 %; the reference takes ~25 s)."""
    from powertrain_cosim.cosim.monolithic import compare, reference_for

    path = ROOT / "scenarios" / "udds.yaml"
    names = ["car.speed", "engine.fuel_mass_used"]
    ref = reference_for(path, names, stop_time=60.0, output_interval=0.1)
    c = compare(path, cosim.load_scenario(path).algorithm.step, ref, names, stop_time=60.0)
    assert not c.error, c.error
    assert c.max_error["car.speed"] < 0.005 * c.scale["car.speed"]
    fuel_ref, fuel = ref.result["engine.fuel_mass_used"][-1], c.result["engine.fuel_mass_used"][-1]
    assert fuel == pytest.approx(fuel_ref, rel=5e-3)


@pytest.mark.slow
def test_wltc_fast_first_160_s_agrees_with_the_monolithic_reference():
    """scenarios/wltc_fast.yaml (the driver at 20 ms, the drive line at 40 ms and at 20 ms near a shift line)
    over the WLTC's first 160 s, its first stops and the 1-2 upshift at 150 s, against the monolithic
    reference: the speed within 0.5 % of the cycle's peak (131.3 km/h, UN GTR 15), the cycles' goal
    (docs/performance.md). Measured: 0.105 m/s at the stop at 99.2 s; without the refinement the 40 ms
    exchange leaves the car 0.01 m/s fast where it cruises on the 1-2 line and upshifts 0.7 s early: 0.197 m/s
    at 149.9 s, above it. The fuel within 0.5 % (measured -0.20 %; over the whole cycle the goal is 0.1 %,
    which the benchmark measures; over 160 s of launches, stops and idling the relative error is larger:
    -0.49 % without the refinement, -0.12 % at the shipped steps)."""
    from powertrain_cosim.cosim.monolithic import compare, reference_for

    path = ROOT / "scenarios" / "wltc_fast.yaml"
    names = ["car.speed", "engine.fuel_mass_used"]
    ref = reference_for(path, names, stop_time=160.0, output_interval=0.1)
    c = compare(path, cosim.load_scenario(path).algorithm.step, ref, names, stop_time=160.0)
    assert not c.error, c.error
    assert c.max_error["car.speed"] < 0.005 * 131.3 / 3.6
    fuel_ref, fuel = ref.result["engine.fuel_mass_used"][-1], c.result["engine.fuel_mass_used"][-1]
    assert fuel == pytest.approx(fuel_ref, rel=5e-3)
