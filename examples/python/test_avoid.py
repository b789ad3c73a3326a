"""The detect-and-avoid example as its own process against a live crossing run: the report's losses of separation
are several without it and zero with it, climbing or sidestepping. The three runs fly at once, each on its own hub,
so the test takes one run's real time (25 s of scenario)."""

import json
import os
import sys
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "packages/client-py/tests"))

from hubproc import Proc, proc_ready, spawn_hub, token  # noqa: E402

SCENARIO = "scenarios/quad-crossing.json"
GUARDED = ("climb", "sidestep")


def live_run(base: str, out: Path) -> Proc:
    env = dict(os.environ, CAM_TOKEN=token("service", sub="cam-run"))
    return Proc(["node", "packages/services/bin/cam.mjs", "run", SCENARIO, "--hub", base, "--quiet", "--out", str(out)],
                env, f"cam run on {base}")


def losses(report_path: Path) -> list[str]:
    return list(json.loads(report_path.read_text())["separation"]["lossPairs"])


def events(proc: Proc, name: str) -> list[dict[str, Any]]:
    return [json.loads(line) for line in proc.lines if line.startswith(f'{{"event": "{name}"')]


@pytest.mark.timeout(300)
def test_avoid_turns_the_crossing_runs_losses_from_several_to_zero(tmp_path: Path) -> None:
    procs: list[Proc] = []
    try:
        spawned = [spawn_hub() for _ in range(1 + len(GUARDED))]  # starting at once: the start-up is the slow part
        procs += spawned
        bases = [proc_ready(hub)[1] for hub in spawned]
        plain, guarded = bases[0], dict(zip(GUARDED, bases[1:]))
        modules = {}
        for manoeuvre, base in guarded.items():
            env = dict(os.environ, CAM_TOKEN=token("operator", sub="avoid"))
            modules[manoeuvre] = Proc([sys.executable, str(REPO / "examples/python/avoid.py"), "--hub", base + "/hub",
                                       "--manoeuvre", manoeuvre], env, f"avoid ({manoeuvre})")
            procs.append(modules[manoeuvre])
        for module in modules.values():
            module.wait_line(r"avoid: ready on", 60)
        runs = [live_run(plain, tmp_path / "plain.json")]
        runs += [live_run(base, tmp_path / f"{manoeuvre}.json") for manoeuvre, base in guarded.items()]
        procs += runs
        for run in runs:
            assert run.wait(180) == 0, "\n".join(run.lines[-30:])

        without = losses(tmp_path / "plain.json")
        print(f"losses of separation without the module: {len(without)} {without}")
        assert len(without) >= 3, without  # every crossing pair, straight through (5 when the run is on time)
        for manoeuvre, module in modules.items():
            with_it, done, resumed = losses(tmp_path / f"{manoeuvre}.json"), events(module, "manoeuvre"), events(module, "resume")
            print(f"with the module ({manoeuvre}): {len(with_it)}; {len(done)} manoeuvres, {len(resumed)} resumptions")
            assert with_it == [], (manoeuvre, with_it, module.lines[-30:])
            # Each manoeuvre went to the lower-priority (northbound) vehicle of its pair; each came back to its route.
            assert done and all(m["agent"].startswith("north-") and m["kind"] == manoeuvre for m in done), done
            assert {r["agent"] for r in resumed} == {m["agent"] for m in done}
            assert all(r["task"] == "waypoints" for r in resumed), resumed
    finally:
        for proc in reversed(procs):
            proc.stop()
