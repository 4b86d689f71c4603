"""Object specs, the signed distance field against exact distances, and the swarm kernel."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_synthesis.objects import parse_object_spec
from grasp_synthesis.sdf import SignedDistanceField, exact_signed_distance, inside


@pytest.mark.parametrize("spec, extents", [
    ("cube:0.05", (0.05, 0.05, 0.05)), ("box:0.1:0.04:0.2", (0.1, 0.04, 0.2)),
    ("cylinder:0.03:0.12", (0.06, 0.06, 0.12)), ("sphere:0.04", (0.08, 0.08, 0.08)),
    ("pyramid:0.08:0.06", (0.08, 0.08, 0.06))])
def test_primitives_rest_on_the_table_centred(spec: str, extents) -> None:
    obj = parse_object_spec(spec, mass=0.2, friction=0.5)
    assert obj.mesh.is_watertight
    np.testing.assert_allclose(obj.extents, extents, atol=2e-3)
    lo, hi = obj.mesh.bounds
    assert lo[2] == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose((lo[:2] + hi[:2]) / 2, 0.0, atol=1e-9)
    assert obj.mass == 0.2 and obj.friction == 0.5


def test_urdf_pieces_are_fused_watertight_with_the_urdf_mass() -> None:
    obj = parse_object_spec("urdf:duck_vhacd.urdf")
    assert obj.mesh.is_watertight and obj.urdf_path.endswith("duck_vhacd.urdf")
    assert obj.mass == pytest.approx(0.1) and obj.friction == pytest.approx(1.0)
    assert 0.05 < obj.extents.max() < 0.1


@pytest.mark.parametrize("spec, words", [
    ("cube:abc", "numbers"), ("cube:5", "lie in"), ("torus:0.1", "unknown kind"),
    ("mesh:/no/such/file.obj", "no such file"), ("box:0.1:0.1", "expected 3"),
    ("urdf:no_such.urdf", "no such URDF")])
def test_bad_specs_say_why(spec: str, words: str) -> None:
    with pytest.raises(ValueError, match=words):
        parse_object_spec(spec)


def test_a_mesh_without_volume_is_refused(tmp_path) -> None:
    path = tmp_path / "flat.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(ValueError, match="object spec"):
        parse_object_spec(f"mesh:{path}")


def test_exact_distance_of_a_sphere_and_the_grid_near_its_surface() -> None:
    obj = parse_object_spec("sphere:0.04")
    centre = np.array([0, 0, 0.04])
    rng = np.random.default_rng(0)
    points = centre + rng.normal(size=(400, 3)) * 0.03
    truth = np.linalg.norm(points - centre, axis=1) - 0.04
    exact = exact_signed_distance(obj.mesh, points)
    np.testing.assert_allclose(exact, truth, atol=4e-4)  # the icosphere's facets
    field = SignedDistanceField.from_mesh(obj.mesh)
    near = np.abs(exact) < 0.005
    assert np.abs(field(points[near]) - exact[near]).max() < 1e-3
    clear = np.abs(truth) > 1e-3  # off the facets' chordal gap
    np.testing.assert_array_equal(inside(obj.mesh, points)[clear], truth[clear] < 0)


def test_grid_gradient_is_the_outward_normal_of_a_cube_face() -> None:
    obj = parse_object_spec("cube:0.06")
    field = SignedDistanceField.from_mesh(obj.mesh)
    values = field.with_gradient(np.array([[0.0305, 0.004, 0.03], [0.0, 0.0, 0.062]]))
    np.testing.assert_allclose(values[:, 0], [0.0005, 0.002], atol=2e-4)
    np.testing.assert_allclose(values[0, 1:], [1, 0, 0], atol=0.05)
    np.testing.assert_allclose(values[1, 1:], [0, 0, 1], atol=0.05)
