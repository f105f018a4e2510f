"""`flexflight bench`: throughput of the jitted RK4 core (prints figures, asserts nothing).

Each figure is the median of several repetitions measured in this one run;
the machine is shared, so compare figures side by side, not across runs.
The jitted loop is also timed in CPU time of this thread (time.thread_time),
which other processes on the machine disturb much less than wall time.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from flexflight.server.core import flat
from flexflight.server.ensemble import bench as ensemble_bench
from flexflight.server.sim import Simulation
from flexflight.server.vehicle import DEFAULT_VEHICLE_PATH, load_vehicle
from flexflight.server.vehicle.synthetic import with_modes


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--steps", type=int, default=1_000_000, help="steps per jitted-loop repetition")
    parser.add_argument("--repeat", type=int, default=5, help="repetitions (the median is reported)")
    ensemble_bench.add_arguments(parser)


def _median_rate(fn, count: int, repeat: int, clock=time.perf_counter) -> float:
    rates = []
    for _ in range(repeat):
        start = clock()
        fn()
        rates.append(count / (clock() - start))
    return statistics.median(rates)


def jitted_loop_rate(sim: Simulation, steps: int, repeat: int, clock=time.perf_counter) -> float:
    sim.step(10)  # compile / warm
    args = (sim.x, sim.u_applied, sim.u_command, sim._limits, sim.dt)

    def run():
        flat.steps(*args, steps, sim._flat_params, sim._workspace)

    return _median_rate(run, steps, repeat, clock)


def python_call_us(sim: Simulation, calls: int, repeat: int) -> float:
    x, u, dt, fp, ws = sim.x, sim.u_applied, sim.dt, sim._flat_params, sim._workspace
    flat.step(x, u, dt, fp, ws)

    def run():
        for _ in range(calls):
            flat.step(x, u, dt, fp, ws)

    return 1e6 / _median_rate(run, calls, repeat)


def run(args: argparse.Namespace) -> int:
    if args.ensemble:
        return ensemble_bench.run(args)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"machine: {os.cpu_count()} cores, load average {load:.2f} (1 min)")
    b1 = load_vehicle(DEFAULT_VEHICLE_PATH)
    sim = Simulation(b1)
    rate = jitted_loop_rate(sim, args.steps, args.repeat)
    print(f"B-1 (4 modes), jitted n-step loop : {rate:12,.0f} steps/s  (median of {args.repeat})")
    rate_cpu = jitted_loop_rate(sim, args.steps, args.repeat, time.thread_time)
    print(f"B-1, jitted loop in CPU time      : {rate_cpu:12,.0f} steps/s  (thread CPU time, load-insensitive)")
    per_call = python_call_us(sim, 100_000, args.repeat)
    print(f"B-1, one step called from Python  : {per_call:12.2f} us/step")
    sim_step = Simulation(b1)
    sim_step.step(1)
    n = 50_000
    rate_sim = _median_rate(lambda: [sim_step.step(1) for _ in range(n)], n, args.repeat)
    print(f"B-1, Simulation.step(1) (checked) : {1e6 / rate_sim:12.2f} us/step")
    big = Simulation(with_modes(b1, 50))
    rate50 = jitted_loop_rate(big, max(args.steps // 10, 10_000), args.repeat)
    print(f"synthetic 50-mode vehicle         : {rate50:12,.0f} steps/s  ({rate50 / 1000:.0f}x real time at 1 kHz)")
    print(f"ratio B-1 / 50-mode               : {rate / rate50:12.1f}")
    assert np.all(np.isfinite(sim.x)) and np.all(np.isfinite(big.x))
    return 0
