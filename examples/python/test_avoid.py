"""The detect-and-avoid example as its own process against a live crossing run: the report's losses of separation
are several without it and zero with it. Both runs fly at once, each on its own hub, so the test takes one run's
real time (25 s of scenario)."""

import json
import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "packages/client-py/tests"))

from hubproc import Proc, start_hub, token  # noqa: E402

SCENARIO = "scenarios/quad-crossing.json"


def live_run(base: str, out: Path) -> Proc:
    env = dict(os.environ, CAM_TOKEN=token("service", sub="cam-run"))
    return Proc(["node", "packages/services/bin/cam.mjs", "run", SCENARIO, "--hub", base,
                 "--quiet", "--out", str(out)], env, f"cam run on {base}")


def losses(report_path: Path) -> list[str]:
    report = json.loads(report_path.read_text())
    return list(report["separation"]["lossPairs"])


@pytest.mark.timeout(240)
def test_avoid_turns_the_crossing_runs_losses_from_several_to_zero(tmp_path: Path) -> None:
    hubs = [start_hub(), start_hub()]
    procs: list[Proc] = [h for h, _ in hubs]
    try:
        (_, plain), (_, guarded) = hubs
        env = dict(os.environ, CAM_TOKEN=token("operator", sub="avoid"))
        avoid = Proc([sys.executable, str(REPO / "examples/python/avoid.py"), "--hub", guarded + "/hub"], env, "avoid")
        procs.append(avoid)
        avoid.wait_line(r"avoid: ready on", 60)
        runs = [live_run(plain, tmp_path / "plain.json"), live_run(guarded, tmp_path / "avoid.json")]
        procs += runs
        for run in runs:
            assert run.wait(180) == 0, "\n".join(run.lines[-30:])
        without, with_avoid = losses(tmp_path / "plain.json"), losses(tmp_path / "avoid.json")
        manoeuvres = [json.loads(line) for line in avoid.lines if line.startswith('{"event": "manoeuvre"')]
        resumed = [json.loads(line) for line in avoid.lines if line.startswith('{"event": "resume"')]
        print(f"losses of separation without the module: {len(without)} {without}; with it: {len(with_avoid)}; "
              f"{len(manoeuvres)} manoeuvres, {len(resumed)} resumptions")
        assert len(without) >= 3, without  # every crossing pair, straight through (5 when the run is on time)
        assert with_avoid == [], "\n".join(avoid.lines[-30:])
        # Each manoeuvre went to the lower-priority (northbound) vehicle of its pair, and each came back to its route.
        assert manoeuvres and all(m["agent"].startswith("north-") for m in manoeuvres), manoeuvres
        assert {r["agent"] for r in resumed} == {m["agent"] for m in manoeuvres}
        assert all(r["task"] == "waypoints" for r in resumed), resumed
    finally:
        for proc in reversed(procs):
            proc.stop()
