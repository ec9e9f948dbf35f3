"""The benchmark's targets and their verdicts (pure functions of the measurements)."""

from __future__ import annotations

#: Targets of the benchmark (those of the C engine, docs/benchmark.md); "le" means the
#: value must be <= the target.
TARGETS = {
    "ftnsm_kernel_ms": 20.0,
    "ftnsm_run_ms": 25.0,
    "ftnsm_speedup_vs_python": 100.0,
    "batch_ns_per_sample_step_per_core": 500.0,
    "realtime_median_us": 0.3,
    "warm_start_s": 0.5,
    "memory_10k_runs_mib": 1024.0,
    "c_step_median_us": 0.2,
    # a robot from a URDF (the Panda), the kinematic tree, and the start of a new process
    "robot_run_s": 0.4,
    "robot_ratio_to_paper": 30.0,
    "robot_forward_us": 3.0,
    "robot_batch_us_per_core": 15.0,
    "cold_start_paper_s": 0.5,
    "cold_start_robot_s": 3.0,
}


def evaluate_targets(res) -> list:
    """[(target, value, limit, met)] for the issue's targets."""
    rows = []
    f = res["single"]["controllers"]["ftnsm"]
    T = res["single"]["t_final"]
    rows.append({"target": f"FTNSM {T:g} s run, the engine's loop", "value": 1e3 * f["kernel_s"],
                 "unit": "ms", "limit": TARGETS["ftnsm_kernel_ms"] * T / 30.0, "le": True})
    rows.append({"target": f"FTNSM {T:g} s run, whole simulate() call", "value": 1e3 * f["call_s"],
                 "unit": "ms", "limit": TARGETS["ftnsm_run_ms"] * T / 30.0, "le": True})
    rows.append({"target": "FTNSM speed-up over the Python-object loop", "value": f["speedup"],
                 "unit": "x", "limit": TARGETS["ftnsm_speedup_vs_python"], "le": False})
    one = [r for r in res["batch"]["rows"] if r["threads"] == 1]
    best = min(r["ns_per_sample_step_per_core"] for r in one)
    rows.append({"target": "batch FTNSM, best ns per sample-step on 1 core", "value": best, "unit": "ns",
                 "limit": TARGETS["batch_ns_per_sample_step_per_core"], "le": True})
    rows.append({"target": "real-time step median", "value": res["realtime"]["median_us"], "unit": "us",
                 "limit": TARGETS["realtime_median_us"], "le": True})
    rows.append({"target": "new process to first 30 s result, bytecode cached", "value": res["startup"]["warm_s"],
                 "unit": "s", "limit": TARGETS["warm_start_s"], "le": True})
    m = res["memory"]
    rows.append({"target": f"peak memory, {m['B']} runs x 30 s, metrics mode", "value": m["peak_rss_mib"],
                 "unit": "MiB", "limit": TARGETS["memory_10k_runs_mib"], "le": True})
    st = res["startup"]
    if st.get("cold_s") is not None:
        rows.append({"target": "new process to first paper-case 30 s result, nothing cached", "value": st["cold_s"],
                     "unit": "s", "limit": TARGETS["cold_start_paper_s"], "le": True})
    if st.get("robot_cold_s") is not None:
        rows.append({"target": f"new process to first {st['robot']} 30 s result, nothing cached",
                     "value": st["robot_cold_s"], "unit": "s", "limit": TARGETS["cold_start_robot_s"], "le": True})
    rb = res.get("robot")
    if rb and not rb.get("skipped"):
        T = rb["t_final"]
        rows.append({"target": f"{rb['robot']} FTNSM {T:g} s run, the engine's loop", "value": 1e3 * rb["kernel_s"],
                     "unit": "ms", "limit": 1e3 * TARGETS["robot_run_s"] * T / 30.0, "le": True})
        rows.append({"target": f"{rb['robot']} run / paper's arm run, same process", "value": rb["ratio_to_paper"],
                     "unit": "x", "limit": TARGETS["robot_ratio_to_paper"], "le": True})
        rows.append({"target": f"{rb['robot']} forward dynamics alone ({rb['n_dof']} joints)",
                     "value": rb["forward_us"], "unit": "us", "limit": TARGETS["robot_forward_us"], "le": True})
        best = min(r["us_per_sample_step_per_core"] for r in rb["batch"])
        rows.append({"target": f"{rb['robot']} batch, best us per sample-step per core", "value": best,
                     "unit": "us", "limit": TARGETS["robot_batch_us_per_core"], "le": True})
    c = res.get("c_step")
    if c and c.get("median_ns") is not None:
        rows.append({"target": "C step median, FTNSM (C timing loop)", "value": c["median_ns"] / 1e3,
                     "unit": "us", "limit": TARGETS["c_step_median_us"], "le": True})
    for r in rows:
        r["met"] = bool(r["value"] <= r["limit"]) if r["le"] else bool(r["value"] >= r["limit"])
    return rows
