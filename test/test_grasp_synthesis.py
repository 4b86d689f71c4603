"""Grasp synthesis end to end: a grasp of a new object, the CLI's outputs, impossible requests."""

from __future__ import annotations

import json

import numpy as np
import pytest

from grasp_synthesis.grips import GRIPS
from grasp_synthesis.hand import palm_transform, with_palm
from grasp_synthesis.ik import refine_grasp
from grasp_synthesis.objects import parse_object_spec
from grasp_synthesis.plan import Contact, GraspSynthesisError
from grasp_synthesis.sdf import exact_signed_distance
from grasp_synthesis.synthesis import (AUTO_CANDIDATES, AUTO_GRIPS, CANDIDATES, CHECK_SWARMS,
                                       PINCH_LEVER_M, THUMB_OPPOSITION, _yaw_frame,
                                       default_synthesizer, pinch_lever, synthesize,
                                       thumb_opposition)
from hand_tracking.model import BONE_NAMES
from handgrasp.cli import main


@pytest.fixture(scope="module")
def plan():
    return synthesize(parse_object_spec("cube:0.07"), "spherical", target=(0.05, 0.0, 0.12))


def test_the_grasp_of_a_new_cube_is_in_contact_without_penetration_and_holds(plan) -> None:
    assert plan.lp_feasible
    assert plan.max_penetration_mm <= 1.0
    assert plan.max_contact_distance_mm <= 2.0
    assert [c.bone for c in plan.contacts] == [f"{f}_distal" for f in
                                               ("thumb", "index", "middle", "ring", "pinky")]
    # the contacts' bone-frame points land on the surface points at the grasp frame
    synth = default_synthesizer()
    end = plan.phase_ends["closing"]
    transforms = synth.hand.model.bone_transforms(None, None, plan.hand_q[end])
    for c in plan.contacts:
        world = transforms[BONE_NAMES.index(c.bone)] @ np.append(c.local_point, 1.0)
        assert np.linalg.norm(world[:3] - c.surface_point) < 2.5e-3


def test_the_motion_reaches_closes_and_carries_the_object_to_the_target(plan) -> None:
    ends = plan.phase_ends
    assert 0 < ends["reaching"] < ends["closing"] < ends["manipulation"] == len(plan.times) - 1
    np.testing.assert_allclose(np.diff(plan.times), 1 / 120)
    rest = plan.object_poses[: ends["closing"] + 1]
    np.testing.assert_allclose(rest, np.tile([0, 0, 0, 0, 0, 0, 1.0], (len(rest), 1)), atol=1e-9)
    np.testing.assert_allclose(plan.object_poses[-1, :3], [0.05, 0.0, 0.12], atol=0.01)
    # the hand rides with the object: palm minus object position is constant while carrying
    carry = slice(ends["closing"], None)
    offset = plan.hand_q[carry, :3] - plan.object_poses[carry, :3]
    assert np.ptp(offset, axis=0).max() < 1e-6
    # no jumps between phases: the palm moves < 1 cm per frame
    assert np.abs(np.diff(plan.hand_q[:, :3], axis=0)).max() < 0.01
    assert plan.timings_ms["reaching"] < 50 and plan.timings_ms["manipulation"] < 50


@pytest.mark.parametrize("spec, grip, mass, words", [
    ("box:0.3:0.3:0.2", "auto", None, "too large"),
    ("cube:0.07", "spherical", 8.0, "hold 8 kg"),
    ("cube:0.07", "fist", None, "unknown grip"),
])
def test_impossible_requests_fail_with_the_reason(spec, grip, mass, words) -> None:
    with pytest.raises(GraspSynthesisError, match=words):
        synthesize(parse_object_spec(spec, mass=mass), grip)


def test_cli_writes_json_bag_and_film_strip(tmp_path) -> None:
    out = tmp_path / "grasp.json"
    code = main(["synthesize", "--object", "cube:0.07", "--grip", "spherical", "--json", str(out),
                 "--bag", str(tmp_path / "bag"), "--png", str(tmp_path / "strip.png")])
    assert code == 0
    figures = json.loads(out.read_text())
    for key in ("closing_ms", "reaching_ms", "manipulation_ms", "grip", "max_penetration_mm",
                "max_contact_distance_mm", "lp_feasible"):
        assert key in figures
    assert (tmp_path / "strip.png").stat().st_size > 10_000
    from handgrasp.bag import BagReader

    topics = {m.topic for m in BagReader(tmp_path / "bag").messages()}
    assert topics == {"/grasp/trajectory", "/grasp/object_trajectory", "/grasp/result"}


def test_cli_reports_a_bad_mesh(tmp_path) -> None:
    out = tmp_path / "grasp.json"
    assert main(["synthesize", "--object", "mesh:/no/such.obj", "--json", str(out)]) == 1
    figures = json.loads(out.read_text())
    assert figures["ok"] is False and "no such file" in figures["reason"]


def test_auto_finds_a_passing_grip_for_the_large_cube() -> None:
    plan = synthesize(parse_object_spec("cube:0.11"), "auto")
    assert plan.grip in default_synthesizer().models
    assert plan.lp_feasible and plan.max_penetration_mm <= 1.0 and plan.max_contact_distance_mm <= 2.0
    assert plan.holding_force_n > 0.1 * 9.81  # the contacts at least carry the weight


def test_one_swarm_over_several_grips_returns_a_passing_grasp_of_one_of_them() -> None:
    synth = default_synthesizer()
    obj = parse_object_spec("cylinder:0.03:0.1")
    grips = ("spherical", "tripod", "all_but_index")
    attempt = synth.close(obj, grips, seed=0)
    assert attempt.grip in grips and not attempt.reason
    assert attempt.penetration_mm <= 1.0 and attempt.contact_mm <= 2.0 and attempt.lp.feasible
    assert len(attempt.contacts) == len(synth.models[attempt.grip].contact_vertices)


def test_auto_keeps_the_passing_grasp_whose_closing_goes_least_deep() -> None:
    """On the 90 mm cube (seed 0) every passing candidate's closing dips into the cube, the
    first one deepest: auto keeps the clearest; a requested grip keeps the first."""
    synth = default_synthesizer()
    obj = parse_object_spec("cube:0.09")
    grips = tuple(synth.rank_grips(obj)[:AUTO_GRIPS])
    options = dict(candidates=AUTO_CANDIDATES, retry_screened=False)
    passing = [a for a in synth.attempts(obj, grips, **options) if not a.reason]
    depths = [synth.closing_depth_mm(obj, a) for a in passing]
    assert len(passing) >= 2 and min(depths) > 0.0 and depths[0] > min(depths)
    clearest = synth.close(obj, grips, clearest=True, **options)
    assert not clearest.reason and synth.closing_depth_mm(obj, clearest) == min(depths)
    assert np.array_equal(synth.close(obj, grips, **options).q, passing[0].q)
    plan = synthesize(obj, "auto")
    assert plan.grip == clearest.grip
    assert np.isclose(plan.closing_max_penetration_mm, min(depths))


def test_a_pinchs_gravity_lever_is_the_com_offset_across_its_axis() -> None:
    obj = parse_object_spec("cube:0.07")
    com = np.asarray(obj.center_of_mass)

    def pads(*points) -> tuple[Contact, ...]:
        return tuple(Contact("thumb_distal", np.zeros(3), com + np.asarray(p)) for p in points)

    assert pinch_lever(obj, pads((-0.035, 0, 0), (0.035, 0, 0))) == pytest.approx(0.0)
    # an axis 10 mm beside the centre of mass: the weight turns the object about it
    assert pinch_lever(obj, pads((-0.035, 0.01, 0), (0.035, 0.01, 0))) == pytest.approx(0.01)
    # 10 mm above it: the weight pulls straight down through the axis' plane, no torque
    assert pinch_lever(obj, pads((-0.035, 0, 0.01), (0.035, 0, 0.01))) == pytest.approx(0.0)
    assert pinch_lever(obj, pads((-0.035, 0.01, 0), (0.035, 0.01, 0), (0, 0.035, 0))) == 0.0


def test_auto_passes_over_a_pinch_that_gravity_would_twist_out_of_its_pads() -> None:
    """The teddy at seed 2: the first passing candidate is a pinch 26.7 mm beside the centre of
    mass at friction 0.5 (it turned out of the pads in the physics lift); auto takes another."""
    synth = default_synthesizer()
    obj = parse_object_spec("urdf:teddy_vhacd.urdf")
    grips = tuple(synth.rank_grips(obj)[:AUTO_GRIPS])
    options = dict(seed=2, candidates=AUTO_CANDIDATES, retry_screened=False)
    passing = [a for a in synth.attempts(obj, grips, **options) if not a.reason]
    bound = PINCH_LEVER_M * obj.friction
    assert pinch_lever(obj, passing[0].contacts) > bound
    chosen = synth.close(obj, grips, clearest=True, **options)
    assert not chosen.reason and pinch_lever(obj, chosen.contacts) <= bound
    # a requested grip is not screened
    assert np.array_equal(synth.close(obj, grips, **options).q, passing[0].q)


def test_the_thumbs_opposition_is_its_most_opposed_contact() -> None:
    pads = tuple(Contact(b, np.zeros(3), np.zeros(3))
                 for b in ("thumb_distal", "middle_distal", "ring_distal"))
    across = np.array([[0, 1.0, 0], [0, -1.0, 0], [0, 0, 1.0]])
    assert thumb_opposition(pads, across) == pytest.approx(1.0)
    # the fingers on the top face, the thumb on a side: nothing squeezes back
    on_top = np.array([[0, 1.0, 0], [0.3, 0, 1.0], [-0.3, 0, 1.0]])
    assert thumb_opposition(pads, on_top) == pytest.approx(0.0)
    assert thumb_opposition(pads[1:], on_top[1:]) == 1.0  # no thumb pad: not judged


def test_auto_passes_over_a_thumb_that_nothing_opposes() -> None:
    """random 002 at seed 2: auto's clearest candidate had the fingers on the object's top and
    the thumb on its side (opposition 0.14; it slid out in the physics lift)."""
    synth = default_synthesizer()
    obj = parse_object_spec("urdf:random_urdfs/002/002.urdf")
    grips = tuple(synth.rank_grips(obj)[:AUTO_GRIPS])
    options = dict(seed=2, candidates=AUTO_CANDIDATES, retry_screened=False)
    passing = [a for a in synth.attempts(obj, grips, **options) if not a.reason]
    assert any(thumb_opposition(a.contacts, a.normals) < THUMB_OPPOSITION for a in passing)
    chosen = synth.close(obj, grips, clearest=True, **options)
    assert not chosen.reason
    assert thumb_opposition(chosen.contacts, chosen.normals) >= THUMB_OPPOSITION


def test_whole_finger_grips_may_touch_with_any_phalanx_on_the_palm_side() -> None:
    synth = default_synthesizer()
    hand = synth.hand
    rest = hand.vertices(np.zeros(33))
    power, spherical = synth.contact_groups("power"), synth.contact_groups("spherical")
    index = power[GRIPS["power"].contact_bones.index("index_distal")]
    bones = {BONE_NAMES[b] for b in hand.dominant[index]}
    assert bones == {"index_proximal", "index_middle", "index_distal"}
    # the palm side only: below the phalanx's centre line with the palm facing -z at rest
    whole = hand.bone_vertices("index_middle")
    assert rest[index[hand.dominant[index] == BONE_NAMES.index("index_middle")], 2].max() \
        < rest[whole, 2].mean()
    # a pad grip's link stays the pad round its annotated vertex; the power thumb too
    tip = spherical[GRIPS["spherical"].contact_bones.index("index_distal")]
    assert {BONE_NAMES[b] for b in hand.dominant[tip]} == {"index_distal"}
    thumb = power[GRIPS["power"].contact_bones.index("thumb_distal")]
    assert {BONE_NAMES[b] for b in hand.dominant[thumb]} == {"thumb_distal"}


def test_power_grasp_of_a_cylinder_touches_with_palm_and_every_finger() -> None:
    """A power grasp wraps the fingers: the palm, the thumb's pad and every finger touch, some
    fingers with a proximal or middle phalanx rather than the tip."""
    plan = synthesize(parse_object_spec("cylinder:0.03:0.1"), "power")
    assert plan.lp_feasible and plan.max_penetration_mm <= 1.0 and plan.max_contact_distance_mm <= 2.0
    fingers = [c.bone.split("_")[0] for c in plan.contacts]
    assert fingers[1:] == ["thumb", "index", "middle", "ring", "pinky"]
    assert plan.contacts[0].bone.endswith("metacarpal")
    assert any(not c.bone.endswith("distal") for c in plan.contacts[2:])


def _best_particle_pose(synth, obj, grip: str) -> np.ndarray:
    """The 33-DoF pose of the swarm's best particle for ``grip`` (seed 0), before any IK."""
    best = synth.close(obj, grip, seed=0, refine=False, candidates=1)
    grasp = synth.models[grip].final_poses(best.alpha[None], np.array([1.0]))[0, 0]
    return with_palm(grasp, _yaw_frame(obj, best.yaw) @ palm_transform(grasp))


def test_ik_clears_a_deep_hook_without_a_free_thumb_stalling_it() -> None:
    """The hook's best particle on the 90 mm cube starts ~7 mm inside it; the thumb, which the
    hook leaves free, once throttled every step (it stayed 5-8 mm inside after 14-30 steps)."""
    synth = default_synthesizer()
    obj = parse_object_spec("cube:0.09")
    field, _ = synth.field(obj)
    q0 = _best_particle_pose(synth, obj, "hook")
    start = exact_signed_distance(obj.mesh, synth.hand.vertices(q0)).min()
    q = refine_grasp(synth.hand, q0, synth.contact_groups("hook"), field, exact_iterations=0)
    vertices = synth.hand.vertices(q)
    signed = exact_signed_distance(obj.mesh, vertices)
    assert start < -0.005
    assert min(signed.min(), vertices[:, 2].min()) > -0.001
    assert all(signed[g].min() < 0.001 for g in synth.contact_groups("hook"))


def test_ik_pulls_each_contact_link_onto_the_object_not_the_table() -> None:
    """The duck's best power particle has its palm 15 mm off the duck but lower over the table:
    an IK that took the nearer of object and table for a link's contact pulled the palm down
    to the table (it stayed 14.5 mm off the duck, held up by the pinky on the table)."""
    synth = default_synthesizer()
    obj = parse_object_spec("urdf:duck_vhacd.urdf")
    field, _ = synth.field(obj)
    q0 = _best_particle_pose(synth, obj, "power")
    groups = synth.contact_groups("power")
    palm = groups[GRIPS["power"].contact_bones.index("palm")]
    start = synth.hand.vertices(q0)
    off = exact_signed_distance(obj.mesh, start[palm]).min()
    assert off > 0.01 and start[palm, 2].min() < off
    q = refine_grasp(synth.hand, q0, groups, field,
                     exact=lambda p: exact_signed_distance(obj.mesh, p))
    vertices = synth.hand.vertices(q)
    signed = exact_signed_distance(obj.mesh, vertices)
    assert all(np.abs(signed[g]).min() < 0.001 for g in groups)
    assert min(signed.min(), vertices[:, 2].min()) > -0.001


def test_lp_screen_keeps_a_holding_grasp_and_rejects_one_resting_on_the_top_face() -> None:
    synth = default_synthesizer()
    obj = parse_object_spec("cube:0.07")
    field, _ = synth.field(obj)
    attempt = synth.close(obj, "spherical", seed=0)
    assert not attempt.reason
    assert synth._holds_before_ik(obj, field, "spherical", attempt.q)
    above = attempt.q.copy()
    above[2] += 0.06  # every fingertip's nearest surface is now the top face: nothing lifts it
    assert not synth._holds_before_ik(obj, field, "spherical", above)


def test_a_plan_check_turns_down_grasps_until_one_passes() -> None:
    """``check`` sees whole plans, first the one synthesis would answer without it; a grasp it
    turns down is replaced by the next acceptable one, and the plan says how many it saw."""
    obj = parse_object_spec("cube:0.07")
    unchecked = synthesize(obj, "spherical")
    seen = []

    def reject_first(plan) -> str:
        seen.append(plan)
        return "turned down" if len(seen) == 1 else ""

    plan = synthesize(obj, "spherical", check=reject_first)
    assert plan.checks == 2 and unchecked.checks == 0
    assert np.array_equal(seen[0].hand_q, unchecked.hand_q)
    assert np.array_equal(plan.hand_q, seen[1].hand_q)
    assert not np.array_equal(plan.hand_q, unchecked.hand_q)
    assert plan.max_penetration_mm <= 1.0 and plan.lp_feasible
    assert plan.timings_ms["check"] >= 0.0 and "check" not in unchecked.timings_ms


def test_synthesis_refuses_when_no_grasp_passes_the_plan_check() -> None:
    synth = default_synthesizer()
    calls = []

    def never(plan) -> str:
        calls.append(plan.grip)
        return "dropped it"

    with pytest.raises(GraspSynthesisError, match="none of the 3 acceptable grasps passed the "
                                                  "plan check.*dropped it"):
        synth.synthesize(parse_object_spec("cube:0.07"), "spherical", check=never, max_checks=3)
    assert calls == ["spherical"] * 3


def test_a_requested_grip_gets_more_swarms_when_the_check_turns_every_grasp_down() -> None:
    synth = default_synthesizer()
    obj = parse_object_spec("cube:0.07")
    first_swarm = sum(not a.reason for a in synth.attempts(obj, "spherical"))
    calls = []

    def never(plan) -> str:
        calls.append(plan)
        return "dropped it"

    with pytest.raises(GraspSynthesisError, match="passed the plan check"):
        synth.synthesize(obj, "spherical", check=never, max_checks=100)
    assert first_swarm < len(calls) <= CHECK_SWARMS * CANDIDATES
    with pytest.raises(GraspSynthesisError, match="max_checks must be at least 1"):
        synth.synthesize(obj, "spherical", check=never, max_checks=0)
