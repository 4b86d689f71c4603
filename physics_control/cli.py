"""``handgrasp eval-grasp``: simulate grasps with a controller and write tables and snapshots.

One object: every requested test (lift, hold6, balls, pulses, mass, friction, transfer) and the
summary figures. ``--object set`` (or several ``--object``): the lift test for each object, one
row each. Plans come from grasp synthesis (``--plan synthesized``, the default) or the scripted
power grasp fixture (``--plan fixture``, a test tool that needs no synthesis). ``--fallback N``:
when a synthesized plan's lift fails, the lifts of up to N plans of the synthesizer's next-ranked
grips are simulated too, until one holds (reported beside the first choice, never instead of it).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

#: the synthesis issue's object set (pybullet_data URDFs by relative path)
OBJECT_SET = ("cube:0.05", "cube:0.07", "cube:0.09", "cube:0.11", "cylinder:0.035:0.1",
              "pyramid:0.07:0.07", "urdf:duck_vhacd.urdf", "urdf:teddy_vhacd.urdf",
              "urdf:objects/mug.urdf", "sphere:0.035", "urdf:random_urdfs/000/000.urdf",
              "urdf:random_urdfs/001/001.urdf", "urdf:random_urdfs/002/002.urdf")


def register(subparsers: argparse._SubParsersAction) -> None:
    from .options import MODES, TESTS

    parser = subparsers.add_parser("eval-grasp", help="physics-based grasp control: evaluation",
                                   description=__doc__,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--object", action="append", metavar="SPEC", required=True,
                        help="object spec as for handgrasp synthesize (repeatable), or 'set'")
    parser.add_argument("--grip", default="auto", help="grip mode or 'auto' (default)")
    parser.add_argument("--plan", choices=("synthesized", "fixture"), default="synthesized",
                        help="where the kinematic plan comes from (default: synthesized)")
    parser.add_argument("--mass", type=float, help="object mass, kg")
    parser.add_argument("--friction", type=float, help="object friction coefficient")
    parser.add_argument("--controller", choices=MODES, default="full")
    parser.add_argument("--object-gains", type=float, nargs=2, metavar=("KP", "KD"),
                        help="virtual-force gains per unit mass/inertia at friction 1, scaled by the "
                             "object's friction, for translation and rotation (default 1000 150 "
                             "and 1000 60; Table III.1: 5 0.5)")
    parser.add_argument("--grip-floor", type=float, default=None, metavar="WEIGHTS",
                        help="least normal force per contact patch in object weights "
                             "(default physics_control.episode.GRIP_FLOOR; 0: the paper's QP)")
    parser.add_argument("--grip-total", type=float, default=None, metavar="WEIGHTS",
                        help="least normal force the squeezing patches share, in object weights "
                             "(default physics_control.episode.GRIP_TOTAL; 0: the floor alone)")
    parser.add_argument("--friction-margin", type=float, default=None, metavar="FRACTION",
                        help="the QP's friction as a fraction of the object's "
                             "(default physics_control.episode.FRICTION_MARGIN)")
    parser.add_argument("--press", type=float, default=None, metavar="M",
                        help="depth the planned contact fingers are pressed into the object "
                             "after closing (default physics_control.press.PRESS_M; 0: the "
                             "plan's grasp pose)")
    parser.add_argument("--tests", default="lift,hold6,balls,pulses,mass,friction",
                        help=f"comma-separated, of {','.join(TESTS)}")
    parser.add_argument("--fallback", type=int, default=0, metavar="N",
                        help="after a failed lift, try up to N plans of the synthesizer's "
                             "next-ranked grips (default 0: the first choice only)")
    parser.add_argument("--json", type=Path, metavar="OUT.json", help="write the report here")
    parser.add_argument("--markdown", type=Path, metavar="OUT.md",
                        help="tables in Markdown (default: next to --json)")
    parser.add_argument("--snapshots", type=Path, metavar="DIR",
                        help="PNG snapshots with contact-force arrows (one per object)")
    parser.set_defaults(func=main)


def make_plan(spec: str, grip: str, source: str, mass: float | None, friction: float | None):
    """The grasp plan for one object: ValueError (with the reason) when there is none."""
    from grasp_synthesis.objects import parse_object_spec

    obj = parse_object_spec(spec, mass=mass, friction=friction)
    if source == "fixture":
        from .fixture import power_grasp_plan

        if grip not in ("auto", "power"):
            raise ValueError(f"the fixture plan is a power grasp only, not {grip!r}")
        return power_grasp_plan(obj)
    try:
        from grasp_synthesis.synthesis import synthesize
    except ImportError as error:
        raise ValueError(f"grasp synthesis is not available ({error}); use --plan fixture") from None
    return synthesize(obj, grip=grip)


def main(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from .evaluation import evaluate
    from .report import markdown_report, markdown_set

    specs = [s for spec in args.object for s in (OBJECT_SET if spec == "set" else [spec])]
    tests = tuple(t for t in args.tests.split(",") if t)
    single = len(specs) == 1
    if args.snapshots is not None:
        args.snapshots.mkdir(parents=True, exist_ok=True)
    reports = []
    bar = tqdm(total=len(specs), desc="eval-grasp", unit="object", disable=single)
    for spec in specs:
        start = time.perf_counter()
        try:
            plan = make_plan(spec, args.grip, args.plan, args.mass, args.friction)
            report = evaluate(plan, args.controller, tests if single else ("lift",),
                              table=_gains(args.object_gains), **_qp_options(args),
                              on_world=_snapshot_writer(args.snapshots, spec),
                              progress=(lambda label: print(f"  {label}", file=sys.stderr))
                              if single else None)
            if args.fallback and args.plan == "synthesized" and not report.get("lift_success"):
                report["fallback"] = _fallback(plan, args)
        except ValueError as error:  # no plan, bad spec, zero mass, ...
            report = {"object": spec, "controller": args.controller, "error": str(error)}
            print(f"eval-grasp: {spec}: {error}", file=sys.stderr)
        report["wall_s"] = time.perf_counter() - start
        reports.append(report)
        bar.update()
    bar.close()
    out = reports[0] if single else _set_summary(reports, args.controller)
    text = markdown_report(out) if single else markdown_set(out)
    print(text)
    if args.json is not None:
        from handgrasp.bench.report import write_json

        write_json(args.json, out)
    markdown = args.markdown or (args.json.with_suffix(".md") if args.json else None)
    if markdown is not None:
        markdown.write_text(text + "\n")
    return 1 if any("error" in r for r in reports) and single else 0


def _fallback(plan, args: argparse.Namespace) -> list[dict]:
    """The lifts of up to ``args.fallback`` plans of the grips the synthesizer ranks after the
    failed plan's, in its order, until one holds (grips without a plan are listed, not counted)."""
    from grasp_synthesis.synthesis import default_synthesizer, synthesize

    from .evaluation import evaluate

    tried: list[dict] = []
    ranked = [g for g in default_synthesizer().rank_grips(plan.object) if g != plan.grip]
    for grip in ranked:
        if sum("lift" in t for t in tried) >= args.fallback:
            break
        try:
            alternative = synthesize(plan.object, grip=grip)
        except ValueError as error:
            tried.append({"grip": grip, "error": str(error)})
            continue
        report = evaluate(alternative, args.controller, ("lift",),
                          table=_gains(args.object_gains), **_qp_options(args))
        tried.append({"grip": grip, "lift": report["tests"]["lift"]})
        if report["lift_success"]:
            break
    return tried


def _gains(object_gains: list[float] | None) -> dict[str, tuple[float, float]]:
    from .controller import CONTROL_GAINS

    table = dict(CONTROL_GAINS)
    if object_gains is not None:
        table["object_translate"] = table["object_rotate"] = tuple(object_gains)
    return table


def _qp_options(args: argparse.Namespace) -> dict[str, float]:
    options = {"grip_floor": args.grip_floor, "friction_margin": args.friction_margin,
               "press": args.press, "grip_total": args.grip_total}
    return {k: v for k, v in options.items() if v is not None}


def _set_summary(reports: list[dict], controller: str) -> dict:
    done = [r for r in reports if "lift_success" in r]
    ok = sum(bool(r["lift_success"]) for r in done)
    rescued = sum(any(t.get("lift", {}).get("success") for t in r.get("fallback", ()))
                  for r in done)
    n = len(reports)
    return {"controller": controller, "objects": reports,
            "lift_success_rate": ok / n if n else None, "lift_success": ok, "attempted": n,
            "lift_success_with_fallback": ok + rescued,
            "lift_success_rate_with_fallback": (ok + rescued) / n if n else None}


def _snapshot_writer(directory: Path | None, spec: str):
    if directory is None:
        return None
    from .snapshot import render_snapshot

    name = spec.replace(":", "_").replace("/", "_").replace(".", "_")

    def write(world, label: str) -> None:
        if label == "lift":
            render_snapshot(world, directory / f"{name}.png", f"{spec} - end of the hold")
    return write
