"""Tests of dr_ugv_pursuit.path against hand geometry and brute force on dense resamplings."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from dr_ugv_pursuit.path import PathFileError, Polyline, h_path, load_path, path_from_dict

REPO = Path(__file__).resolve().parents[2]
L_SHAPE = Polyline([(0.0, 0.0), (3.0, 0.0), (3.0, 4.0)])  # a 3-4 right angle, length 7


def dense(path: Polyline, step: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Arc lengths and points every <= step metres, built from the vertices only (a second method)."""
    s_all, p_all = [], []
    for a, b, s0 in zip(path.points[:-1], path.points[1:], path.cumulative_length[:-1], strict=True):
        n = max(2, int(np.ceil(np.hypot(*(b - a)) / step)) + 1)
        t = np.linspace(0.0, 1.0, n)
        s_all.append(s0 + t * np.hypot(*(b - a)))
        p_all.append(a + t[:, None] * (b - a))
    return np.concatenate(s_all), np.concatenate(p_all)


def test_arc_length_and_interpolation_by_hand():
    assert np.allclose(L_SHAPE.cumulative_length, [0.0, 3.0, 7.0])
    assert L_SHAPE.length == 7.0
    assert np.allclose(L_SHAPE.point_at(1.5), [1.5, 0.0])
    assert np.allclose(L_SHAPE.point_at(5.0), [3.0, 2.0])
    assert np.allclose(L_SHAPE.point_at(3.0), [3.0, 0.0])
    assert np.allclose(L_SHAPE.point_at(-1.0), [0.0, 0.0])
    assert np.allclose(L_SHAPE.point_at(9.0), [3.0, 4.0])


def test_segment_convention_and_heading():
    # A vertex belongs to the segment starting there; the end to the last segment.
    assert [L_SHAPE.segment_at(s) for s in (0.0, 2.9, 3.0, 7.0, 8.0)] == [0, 0, 1, 1, 1]
    assert L_SHAPE.heading(0) == 0.0
    assert L_SHAPE.heading_at(5.0) == pytest.approx(math.pi / 2)
    assert Polyline([(0, 0), (-1, -1)]).heading(0) == pytest.approx(-3 * math.pi / 4)


def test_cross_track_sign_is_positive_left_of_the_direction():
    east = Polyline([(0.0, 0.0), (2.0, 0.0)])
    west = Polyline([(2.0, 0.0), (0.0, 0.0)])
    assert east.project((1.0, 0.5)).cross_track == pytest.approx(0.5)
    assert east.project((1.0, -0.5)).cross_track == pytest.approx(-0.5)
    assert west.project((1.0, 0.5)).cross_track == pytest.approx(-0.5)
    proj = east.project((1.25, -0.5))
    assert proj.segment == 0 and proj.s == pytest.approx(1.25) and np.allclose(proj.point, [1.25, 0.0])


def test_projection_matches_brute_force_on_random_points():
    rng = np.random.default_rng(7)
    pts = np.cumsum(rng.uniform(-1.0, 1.0, size=(12, 2)), axis=0)
    for path in (Polyline(pts), h_path(1.5, 1.0)):
        s_d, p_d = dense(path)
        for q in rng.uniform(-2.0, 3.0, size=(200, 2)):
            proj = path.project(q)
            d_brute = np.hypot(*(p_d - q).T).min()
            # Dense samples are <= 1 mm apart, so the true distance is within 0.5 mm below them.
            assert d_brute - 5e-4 <= proj.distance <= d_brute + 1e-12
            assert np.allclose(path.point_at(proj.s), proj.point)
            assert proj.distance == pytest.approx(np.hypot(*(q - proj.point)))


def test_windowed_projection_matches_brute_force_inside_the_window():
    rng = np.random.default_rng(3)
    path = h_path(1.0, 1.0)
    s_d, p_d = dense(path)
    for _ in range(200):
        lo, hi = np.sort(rng.uniform(0.0, path.length, 2))
        q = rng.uniform(-0.5, 1.5, 2)
        proj = path.project(q, lo, hi)
        inside = (s_d >= lo) & (s_d <= hi)
        d_brute = np.hypot(*(p_d[inside] - q).T).min() if inside.any() else np.inf
        assert lo - 1e-12 <= proj.s <= hi + 1e-12
        assert proj.distance <= d_brute + 1e-12
        assert proj.distance >= min(d_brute, np.hypot(*(path.point_at(lo) - q)),
                                    np.hypot(*(path.point_at(hi) - q))) - 5e-4


def test_window_clips_inside_a_segment():
    line = Polyline([(0.0, 0.0), (10.0, 0.0)])
    proj = line.project((2.0, 1.0), s_min=5.0, s_max=8.0)
    assert proj.s == pytest.approx(5.0) and proj.distance == pytest.approx(math.hypot(3.0, 1.0))


def test_window_picks_the_retraced_leg_and_ties_go_to_the_first():
    path = h_path(1.0, 1.0)
    # (0.01, 0.25) is 1 cm from the left lower half leg, driven up first (s = 0.25, segment 0) and
    # down at the end (s = 5.75, segment 7): +x is right of "up" and left of "down".
    first = path.project((0.01, 0.25))
    assert (first.segment, first.s, first.cross_track) == (0, pytest.approx(0.25), pytest.approx(-0.01))
    last = path.project((0.01, 0.25), s_min=4.0)
    assert (last.segment, last.s, last.cross_track) == (7, pytest.approx(5.75), pytest.approx(0.01))


def test_h_path_vertices_length_and_cusps():
    path = h_path(width=2.0, height=1.0, origin=(1.0, -1.0))
    expected = [(0, 0), (0, 1), (0, 0.5), (2, 0.5), (2, 1), (2, 0), (2, 0.5), (0, 0.5), (0, 0)]
    assert np.allclose(path.points, np.array(expected) + (1.0, -1.0))
    assert path.length == pytest.approx(4 * 1.0 + 2 * 2.0)
    # Reversals at the tops of both legs and the bottom of the right one: s = h, 2h + w, 3h + w.
    assert np.allclose(path.cusps(), [1.0, 4.0, 5.0])
    seg = np.diff(path.points, axis=0)
    a, b = seg[:-1], seg[1:]
    turns = np.degrees(np.abs(np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.einsum('ij,ij->i', a, b))))
    assert np.allclose(turns, [180, 90, 90, 180, 180, 90, 90])


def test_h_path_drives_every_piece_twice_in_opposite_directions():
    path = h_path(1.0, 1.0)
    s_d, p_d = dense(path, 0.01)
    seg_of = np.array([path.segment_at(s) for s in s_d])
    heading = np.array([path.heading(i) for i in range(path.n_segments)])
    for p, i in zip(p_d, seg_of, strict=True):
        on = [j for j in range(path.n_segments) if Polyline(path.points[j:j + 2]).project(p).distance < 1e-9]
        assert any(abs(math.remainder(heading[j] - heading[i] - math.pi, 2 * math.pi)) < 1e-9 for j in on)


@pytest.mark.parametrize('points, match', [
    ([(0.0, 0.0)], 'shape'),
    ([(0.0, 0.0), (math.nan, 1.0)], 'finite'),
    ([(0.0, 0.0), (1.0, 0.0), (1.0, 0.0)], 'zero-length segment at index 1'),
])
def test_polyline_rejects_bad_points(points, match):
    with pytest.raises(ValueError, match=match):
        Polyline(points)


@pytest.mark.parametrize('kwargs, match', [({'width': 0.0}, 'width'), ({'height': math.inf}, 'height'),
                                           ({'width': True}, 'width')])
def test_h_path_rejects_bad_sizes(kwargs, match):
    with pytest.raises(ValueError, match=match):
        h_path(**kwargs)


def test_shipped_h_path_file_is_the_one_metre_h():
    path = load_path(REPO / 'src' / 'dr_ugv_pursuit' / 'paths' / 'h_path.yaml')
    assert path.frame_id == 'odom'
    assert np.array_equal(path.points, h_path(1.0, 1.0).points)


def test_load_points_file(tmp_path):
    f = tmp_path / 'p.yaml'
    f.write_text('frame_id: odom\npoints: [[0, 0], [1, 0], [1, 2.5]]\n')
    path = load_path(f)
    assert np.allclose(path.points, [(0, 0), (1, 0), (1, 2.5)]) and path.length == pytest.approx(3.5)


@pytest.mark.parametrize('data, key, message', [
    ([1, 2], '', 'expected a mapping'),
    ({'pionts': [[0, 0], [1, 0]]}, 'pionts', 'unknown key'),
    ({'points': [[0, 0], [1, 0]], 'h_path': {}}, '', 'exactly one'),
    ({'frame_id': 'odom'}, '', 'exactly one'),
    ({'frame_id': 3, 'points': [[0, 0], [1, 0]]}, 'frame_id', 'non-empty string'),
    ({'points': [[0, 0]]}, 'points', 'at least 2'),
    ({'points': [[0, 0], [1, 0, 2]]}, 'points[1]', 'expected [x, y]'),
    ({'points': [[0, 0], [1, '2']]}, 'points[1]', 'must be a number'),
    ({'points': [[0, 0], [0, 0]]}, 'points[1]', 'repeats'),
    ({'h_path': {'width': -1}}, 'h_path.width', 'must be in [0.001, 10000] m'),
    ({'h_path': {'height': 1e-300}}, 'h_path.height', 'must be in [0.001, 10000] m'),   # no half leg
    ({'h_path': {'height': 'tall'}}, 'h_path.height', 'must be a number'),
    ({'h_path': {'widht': 1}}, 'h_path.widht', 'unknown key'),
    ({'h_path': {'origin': [0]}}, 'h_path.origin', 'expected [x0, y0]'),
    ({'h_path': 1.0}, 'h_path', 'expected a mapping'),
])
def test_path_from_dict_errors_name_the_source_and_key(data, key, message):
    with pytest.raises(PathFileError) as err:
        path_from_dict(data, 'file.yaml')
    assert (err.value.source, err.value.key) == ('file.yaml', key) and message in err.value.message
    assert str(err.value).startswith('file.yaml: ') and '\n' not in str(err.value)


def test_h_path_mapping_defaults_and_origin():
    path = path_from_dict({'h_path': {'width': 2.0, 'origin': [1.0, 2.0]}})
    assert path.frame_id == 'odom'
    assert np.array_equal(path.points, h_path(2.0, 1.0, (1.0, 2.0)).points)


def test_load_path_never_constructs_python_objects(tmp_path):
    f = tmp_path / 'evil.yaml'
    f.write_text('points: !!python/object/apply:os.system ["echo pwned"]\n')
    with pytest.raises(PathFileError, match='not valid YAML'):
        load_path(f)


def test_load_path_reports_missing_file_and_bad_yaml(tmp_path):
    with pytest.raises(PathFileError, match='cannot read'):
        load_path(tmp_path / 'missing.yaml')
    f = tmp_path / 'bad.yaml'
    f.write_text('points: [[0, 0], [1, 0]\n')
    with pytest.raises(PathFileError, match=r'bad.yaml: not valid YAML \(line \d+\)'):
        load_path(f)
