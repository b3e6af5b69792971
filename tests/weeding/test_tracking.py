"""StemTracker: plants fused over frames, one track per plant, nothing lost."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cropsight.errors import InputError
from cropsight.weeding import (
    Plant,
    StemTracker,
    StemTrackingConfig,
    WeedingResult,
    dead_reckoning_pose,
    ground_pose_in_world,
)


def plant(i: int, x_m: float, y_m: float, cut: bool = False, prob: float = 0.9) -> Plant:
    return Plant(plant_id=i, is_crop=prob > 0.5, crop_prob=prob, stem_u_px=0.0,
                 stem_v_px=0.0, stem_x_mm=1e3 * x_m, stem_y_mm=1e3 * y_m, tool_x_mm=0.0,
                 tool_y_mm=0.0, canopy_height_m=0.1, canopy_radius_m=0.08, area_m2=0.01,
                 leaf_count=0, refined=False, from_wavelet=True, area_px=100,
                 cut_by_view=cut)


def frame(t_s: float, plants: list[Plant], ground: bool = True) -> WeedingResult:
    return WeedingResult(t_s=t_s, ok=True, plants=tuple(plants),
                         T_ground_camera=np.eye(4) if ground else None)


def test_stems_fuse_in_the_world_frame_with_cut_views_weighted_down():
    world = np.array([[0.02, 0.30], [-0.01, 0.62]])  # two crops 0.32 m apart along y
    noise = [np.array([0.004, -0.003]), np.array([-0.006, 0.002]), np.array([0.020, 0.015])]
    tracker = StemTracker(StemTrackingConfig(cut_view_weight=0.25))
    for k, travel in enumerate((0.0, 0.1, 0.2)):  # the machine drives 0.1 m per frame
        cut = k == 2
        seen = [plant(j + 1, world[j, 0] + noise[k][0], world[j, 1] - travel + noise[k][1],
                      cut=cut) for j in range(2)]
        assert tracker.update(frame(0.1 * k, seen), dead_reckoning_pose(travel)) == []
    tracks = sorted(tracker.tracks, key=lambda t: t.stem_y_m)
    assert len(tracks) == 2
    w = np.array([1.0, 1.0, 0.25])
    expect = (w[:, None] * np.array(noise)).sum(0) / w.sum()
    for j, t in enumerate(tracks):
        np.testing.assert_allclose(t.stem_xy_m, world[j] + expect, atol=1e-9)
        assert (t.hits, t.whole_hits) == (3, 2)
        assert t.first_t_s == 0.0 and t.last_t_s == pytest.approx(0.2)
        assert t.is_crop and t.crop_prob == pytest.approx(0.9)


def test_tracks_finish_after_max_missed_and_nothing_is_lost():
    tracker = StemTracker(StemTrackingConfig(max_missed=1))
    tracker.update(frame(0.0, [plant(1, 0.0, 0.2), plant(2, 0.0, 0.5, prob=0.2)]), np.eye(4))
    # next frame: only the second plant, and a new one beyond the gate of both
    done = tracker.update(frame(0.1, [plant(1, 0.0, 0.5, prob=0.4), plant(2, 0.1, 0.9)]),
                          np.eye(4))
    assert done == [] and len(tracker.tracks) == 3
    done = tracker.update(frame(0.2, [plant(1, 0.0, 0.5, prob=0.3)]), np.eye(4))
    assert [t.stem_y_m for t in done] == [pytest.approx(0.2)]  # missed twice > max_missed 1
    weed = next(t for t in tracker.tracks if t.stem_y_m == pytest.approx(0.5))
    assert weed.hits == 3 and weed.crop_prob == pytest.approx(0.3) and weed.is_crop is False
    rest = tracker.flush()
    assert len(rest) == 2 and tracker.tracks == ()
    assert len(tracker.finished) == 3


def test_a_frame_without_ground_is_skipped():
    tracker = StemTracker()
    tracker.update(frame(0.0, [plant(1, 0.0, 0.2)]), np.eye(4))
    assert tracker.update(frame(0.1, [], ground=False), np.eye(4)) == []
    assert tracker.update(frame(0.2, [plant(1, 0.0, 0.2)]), None) == []
    assert tracker.skipped == 2
    (t,) = tracker.tracks
    assert t.hits == 1


def test_bad_input_is_refused():
    tracker = StemTracker()
    with pytest.raises(InputError, match="WeedingResult"):
        tracker.update("frame", np.eye(4))
    with pytest.raises(InputError, match="4×4"):
        tracker.update(frame(0.0, [plant(1, 0.0, 0.2)]), np.eye(3))
    with pytest.raises(InputError, match="rotation"):
        tracker.update(frame(0.0, [plant(1, 0.0, 0.2)]), np.diag([2.0, 1.0, 1.0, 1.0]))
    with pytest.raises(InputError, match="no fitted ground"):
        ground_pose_in_world(frame(0.0, [], ground=False), np.eye(4))
    with pytest.raises(InputError, match="finite"):
        dead_reckoning_pose(math.nan)
    with pytest.raises(InputError, match="StemTrackingConfig"):
        StemTracker(config={"gate_m": 0.1})


def test_a_pass_over_a_synthetic_bed_gives_one_track_per_crop():
    from cropsight.synth.weeding import WeedingSceneConfig, render_weeding_sequence
    from cropsight.weeding import WeedingConfig, WeedingPipeline

    seq = render_weeding_sequence(WeedingSceneConfig(crop="lettuce",
                                                     days_after_transplanting=15.0),
                                  frames=3, step_m=0.15, seed=11)
    pipe = WeedingPipeline(WeedingConfig(default_crop="lettuce"))
    tracker = StemTracker(pipe.config.tracking)
    for k, s in enumerate(seq):
        r = pipe.process(s.render.to_frame(t_s=0.1 * k))
        assert r.T_ground_camera is not None
        tracker.update(r, ground_pose_in_world(r, s.render.view.T_ground_camera))
    crops = [t for t in tracker.flush() if t.is_crop]
    whole = [t for t in crops if t.whole_hits > 0]  # plants seen whole at least once
    truth = seq[0].truth.stem_positions_m[:, :2]
    d = np.hypot(*(truth[:, None] - np.array([t.stem_xy_m for t in whole])[None]
                   ).transpose(2, 0, 1))
    nearest = d.min(axis=0)
    assert len(whole) >= 3 and (nearest < 0.02).all() and nearest.mean() < 0.012
    # one track per plant: no true stem has two crop tracks within the gate
    assert ((d < pipe.config.tracking.gate_m).sum(axis=1) <= 1).all()
    assert len(crops) <= len(truth)


def test_a_weeding_run_writes_its_tracked_plants(tmp_path):
    """The runner tracks a recording's plants (poses from the recording) and writes one
    row per plant; every crop seen whole lies on a true stem."""
    import csv

    from cropsight.pipeline.apps import WEEDING_TRACKS_CSV
    from cropsight.pipeline.runner import run
    from cropsight.synth.export import WEEDING_STEP_M, write_recording
    from cropsight.synth.weeding import WeedingSceneConfig, render_weeding_sequence

    scene = WeedingSceneConfig(crop="lettuce", days_after_transplanting=15.0)
    rec = write_recording(tmp_path / "rec", "weeding", frames=3, seed=4, config=scene)
    run("weeding", rec, tmp_path / "run", {"default_crop": "lettuce"}, progress=False)
    with (tmp_path / "run" / WEEDING_TRACKS_CSV).open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    crops = [r for r in rows if r["is_crop"] == "True" and int(r["whole_hits"]) > 0]
    assert crops and all(int(r["hits"]) >= 1 for r in rows)
    # the recording's world frame: frame 0's fitted ground (its origin the camera's foot
    # on the fitted plane, y along travel); the true stems brought into it
    from cropsight.sources import open_source
    from cropsight.weeding import WeedingConfig, WeedingPipeline

    first = render_weeding_sequence(scene, frames=3, step_m=WEEDING_STEP_M, seed=4)[0]
    src = open_source(rec)
    r0 = WeedingPipeline(WeedingConfig(default_crop="lettuce")).process(next(iter(src)))
    src.close()
    T_fit_scene = r0.T_ground_camera @ np.linalg.inv(first.render.view.T_ground_camera)
    stems = first.truth.stem_positions_m
    truth = (stems @ T_fit_scene[:3, :3].T + T_fit_scene[:3, 3])[:, :2]
    est = np.array([[float(r["stem_x_m"]), float(r["stem_y_m"])] for r in crops])
    d = np.hypot(*(truth[:, None] - est[None]).transpose(2, 0, 1)).min(axis=0)
    assert (d < 0.03).all(), d
