"""`resinhr demo`: the offline main job, the most complete thing resinhr runs today.

It reads the bundled motions (real Choregraphe export layouts and motion JSON), verifies them
against NAO V6's body, repairs a deliberately infeasible one into a feasible motion, and renders
the standard postures and the wave's key poses from the body model.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import typer
from rich.console import Console

from resinhr import __version__
from resinhr.cli.check import violations_table
from resinhr.core.config import load_config
from resinhr.motion.examples import EXAMPLES, example_path
from resinhr.motion.formats import load_motion, save_motion
from resinhr.motion.repair import repair
from resinhr.motion.verifier import VerifyContext, verify
from resinhr.robot.balance import TOTAL_MASS, center_of_mass
from resinhr.robot.render import render_poses


def register(app: typer.Typer) -> None:
    @app.command("demo")
    def demo(
        out: Path = typer.Option(Path("out/demo"), "--out", help="folder for the demo's files"),
        config: Path | None = typer.Option(None, "--config", help="TOML config file"),
    ) -> None:
        """Run the offline demo: verify, repair and render NAO V6 motions."""
        console = Console(highlight=False)
        cfg = load_config(config)
        ctx = VerifyContext.from_config(cfg)
        out.mkdir(parents=True, exist_ok=True)
        body = ctx.body
        console.rule(f"resinhr {__version__} — offline demo (simulated NAO V6, no robot, no network)")
        com = center_of_mass(body.posture("StandInit"))
        console.print(
            f"body model: {len(body.names)} joints, {TOTAL_MASS:.3f} kg, speed limits at "
            f"{body.speed_safety_factor:.0%} of no-load; StandInit CoM at x={com[0] * 1000:.1f} mm, "
            f"z={com[2] * 1000:.1f} mm (torso frame)"
        )
        summary: dict = {"motions": {}}
        for name in EXAMPLES:
            tl = load_motion(example_path(name))
            t0 = time.perf_counter()
            violations = verify(tl, ctx)
            ms = (time.perf_counter() - t0) * 1000
            entry = {"duration_s": tl.duration, "keys": tl.key_count, "violations": [v.to_dict() for v in violations]}
            summary["motions"][name] = entry
            if not violations:
                console.print(
                    f"[green]✓[/] {name}: feasible — {tl.duration:.2f} s, {tl.key_count} keys (verified in {ms:.1f} ms)"
                )
                continue
            console.print(violations_table(violations, f"✗ {name}: {len(violations)} violations"))
            result = repair(tl, violations, ctx)
            after = verify(result.timeline, ctx)
            for r in result.repairs:
                console.print(f"  repair: {r.message}")
            fixed_json = save_motion(result.timeline, out / f"{Path(name).stem}.repaired.json")
            fixed_py = save_motion(result.timeline, out / f"{Path(name).stem}.repaired.py", "choregraphe")
            verdict = "[green]feasible[/]" if not after else f"[red]{len(after)} violations[/]"
            console.print(f"  after repair: {verdict}; written to {fixed_json} and {fixed_py}")
            entry["repairs"] = [r.to_dict() for r in result.repairs]
            entry["feasible_after_repair"] = not after
        wave = load_motion(example_path("wave_hello_bezier.py"))
        traj = wave.sample(times=[0.8, 1.2, 1.6, 3.0], all_joints=True)
        poses = [(p, body.posture(p)) for p in ("Zero", "StandInit", "Stand")]
        poses += [(f"wave t={t:.1f}s", traj.pose_at(i)) for i, t in enumerate(traj.times)]
        png = render_poses(poses, out / "poses.png")
        (out / "summary.json").write_text(json.dumps(summary, indent=1), encoding="utf-8")
        console.print(f"poses rendered to {png}; summary in {out / 'summary.json'}")
