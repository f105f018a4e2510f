"""`flexflight bench --ensemble --json`: vehicle-steps per second of the batch kernel (asserts nothing).

Measured in one run, side by side: the ensemble on all cores, the same
ensemble on one core, and the single-vehicle jitted loop (`flat.steps_checked`
on one B-1, what `Simulation.step` runs).  Each figure is the median of
--repeat runs.  The machine may be shared: compare the ratios, not the
absolute figures.  `kernel_code` counts what the compiler made of the batch
kernel: packed (vector) floating-point instructions and calls to libm.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import time

import numba
import numpy as np

from flexflight.server.core import flat
from flexflight.server.ensemble.kernel import run_window
from flexflight.server.ensemble.members import Member, member_simulation, pack
from flexflight.server.ensemble.run import run_batch
from flexflight.server.vehicle import DEFAULT_VEHICLE_PATH

TARGETS = {"ensemble_vehicle_steps_per_s": 4e6, "ratio_all_cores_to_single": 3.3,
           "ensemble_one_core_vehicle_steps_per_s": 2e6}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The --ensemble options (added to `flexflight bench`)."""
    known = parser._option_string_actions
    parser.add_argument("--ensemble", action="store_true", help="benchmark the batch kernel instead (vehicle-steps/s)")
    parser.add_argument("--members", type=int, default=256, help="ensemble members (with --ensemble; default 256)")
    parser.add_argument("--member-steps", type=int, default=2000, help="steps per member per repetition (--ensemble)")
    if "--json" not in known:
        parser.add_argument("--json", action="store_true", help="print one JSON object")
    if "--repeat" not in known:
        parser.add_argument("--repeat", type=int, default=5, help="repetitions (the median is reported)")


def _median(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def kernel_code() -> dict:
    """Counts in the batch kernel's machine code (all callees are compiled into it)."""
    asm = "\n".join(run_window.inspect_asm().values())
    calls = re.findall(r"call[a-z]*\s+\*?[^\n]*?(sin|cos|tan|atan2|asin|acos|pow|exp|log|sqrt)\b", asm)
    counts: dict = {}
    for c in calls:
        counts[c] = counts.get(c, 0) + 1
    return {
        "packed_double_instructions": len(re.findall(r"\bv?\w+pd\s", asm)),
        "scalar_double_instructions": len(re.findall(r"\bv?\w+sd\s", asm)),
        "ymm_or_zmm_operands": len(re.findall(r"%[yz]mm\d+", asm)),
        "libm_call_sites": counts,
    }


def measure(members: int, steps: int, repeat: int) -> dict:
    batch = pack(DEFAULT_VEHICLE_PATH, [Member(name=f"b1-{i}") for i in range(members)], steps, 1000.0, 1.0)
    all_cores = numba.config.NUMBA_NUM_THREADS
    run_batch(batch, 10, 10, keep="summary")  # compile / load
    t_all = _median(lambda: run_batch(batch, steps, steps, keep="summary", threads=all_cores), repeat)
    t_one = _median(lambda: run_batch(batch, steps, steps, keep="summary", threads=1), repeat)
    sim = member_simulation(DEFAULT_VEHICLE_PATH, Member(), 1000.0)
    single_steps = max(steps * 50, 100_000)
    args = (sim.x, sim.u_applied, sim.u_command, sim._limits, sim.dt)

    def single():
        sim.reset()
        flat.steps_checked(*args, single_steps, sim._flat_params, sim._workspace, sim._env)

    single()
    t_single = _median(single, repeat)
    ens, one, solo = members * steps / t_all, members * steps / t_one, single_steps / t_single
    out = {
        "members": members, "steps_per_member": steps, "cores": os.cpu_count(), "numba_threads": all_cores,
        "threading_layer": numba.threading_layer(),
        "load_average_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
        "ensemble_vehicle_steps_per_s": ens, "ensemble_one_core_vehicle_steps_per_s": one,
        "single_vehicle_steps_per_s": solo, "ratio_all_cores_to_single": ens / solo,
        "ratio_one_core_to_single": one / solo, "ratio_all_cores_to_one_core": ens / one,
        "repeat": repeat, "targets": TARGETS,
    }
    out["meets_targets"] = {k: bool(out[k] >= v) for k, v in TARGETS.items()}
    return out


def run(args: argparse.Namespace) -> int:
    if args.members < 1 or args.member_steps < 1:
        raise ValueError("--members and --member-steps must be >= 1")
    result = measure(args.members, args.member_steps, args.repeat)
    result["kernel_code"] = kernel_code()
    assert np.isfinite(result["ensemble_vehicle_steps_per_s"])
    if args.json:
        print(json.dumps(result, indent=1))
    else:
        for key in ("ensemble_vehicle_steps_per_s", "ensemble_one_core_vehicle_steps_per_s",
                    "single_vehicle_steps_per_s"):
            print(f"{key:40s} {result[key]:14,.0f}")
        for key in ("ratio_all_cores_to_single", "ratio_one_core_to_single", "ratio_all_cores_to_one_core"):
            print(f"{key:40s} {result[key]:14.2f}")
        print(f"kernel code: {result['kernel_code']}")
    return 0
