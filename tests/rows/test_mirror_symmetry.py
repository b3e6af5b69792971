"""The rows step is mirror-symmetric: a frame flipped left-right (image, disparity, attitude)
gives ψ and e with the other sign. Asymmetry found this way: the soil fit's strided
columns."""

from __future__ import annotations

import numpy as np
import pytest

from cropsight.camera.frame import Frame
from cropsight.rows import RowsConfig, process
from cropsight.rows.config import GroundConfig
from cropsight.rows.ground import fit_soil_plane, mirror_symmetric_columns
from cropsight.synth.rows import RowsSceneConfig, render_rows

#: x ↦ −x, in the camera frame and in the ground frame alike
MIRROR = np.diag([-1.0, 1.0, 1.0])


def _mirrored(frame: Frame, disparity: np.ndarray) -> tuple[Frame, np.ndarray]:
    """The frame seen in a mirror: images and disparity flipped left-right (the principal
    point of the synthetic rig is the image centre), attitude M R M (a rotation again)."""
    flip = lambda a: np.ascontiguousarray(a[:, ::-1])  # noqa: E731
    mirrored = Frame(t_s=frame.t_s, camera=frame.camera, left=flip(frame.left),
                     right=flip(frame.right), attitude=MIRROR @ frame.attitude @ MIRROR)
    return mirrored, flip(disparity)


@pytest.fixture(scope="module")
def frames():
    out = []
    for path, yaw, x, seed in (("s", 5.0, 0.12, 106), ("o", 3.0, 0.05, 108)):
        cfg = RowsSceneConfig(width_px=320, height_px=240, path=path, camera_yaw_deg=yaw,
                              camera_x_m=x, field_far_m=6.0)
        sample = render_rows(cfg, seed=seed)
        frame = sample.render.to_frame()
        assert abs(frame.camera.rectification.intrinsics.cx - (320 - 1) / 2) < 1e-9
        out.append((frame, sample.render.disparity.astype(np.float32)))
    return out


def test_mirrored_frame_gives_opposite_psi_and_e(frames):
    # rows.follow's crop sample (every 2nd column from column 0) is not mirror-symmetric
    # either (another module; see the report of issue #6): all its pixels here, so only
    # the rest of the step is tested. Before the soil fit sampled mirror-symmetric columns
    # these two frames differed by 0.037° / 0.040° in ψ and 0.6 / 0.9 mm in e
    config = RowsConfig(follow={"sample_stride_px": 1})
    for frame, disparity in frames:
        a = process(frame, config=config, disparity=disparity)
        mirrored, mirrored_disparity = _mirrored(frame, disparity)
        b = process(mirrored, config=config, disparity=mirrored_disparity)
        assert a.ok and b.ok
        assert abs(a.psi_deg) > 1.0  # the test needs a frame with a heading to flip
        assert a.psi_deg + b.psi_deg == pytest.approx(0.0, abs=0.01)
        assert a.e_m + b.e_m == pytest.approx(0.0, abs=2e-4)


def test_soil_plane_of_mirrored_points_is_mirrored():
    rng = np.random.default_rng(3)
    h, w = 60, 81  # 80 = (W − 1) is a multiple of 4: use widths that are not, too
    for width in (w, w + 1, w + 2):
        u, v = np.meshgrid(np.arange(width) - (width - 1) / 2, np.arange(h) + 20.0)
        z = 100.0 / v  # a plane below the camera
        pts = np.stack([u * z / 100.0, v * z / 100.0, z], axis=-1)
        pts += rng.normal(0.0, 0.02, pts.shape)  # rough soil: the robust re-fit keeps some
        soil = rng.random((h, width)) < 0.7
        cfg = GroundConfig(min_soil_points=20)
        n, d = fit_soil_plane(pts.astype(np.float32), soil, cfg)
        mirrored = np.ascontiguousarray((pts * [-1.0, 1.0, 1.0])[:, ::-1]).astype(np.float32)
        n2, d2 = fit_soil_plane(mirrored, np.ascontiguousarray(soil[:, ::-1]), cfg)
        sign = np.sign(n @ (MIRROR @ n2))
        assert sign * (MIRROR @ n2) == pytest.approx(n, abs=1e-5)
        assert sign * d2 == pytest.approx(d, abs=1e-5)


def test_mirror_symmetric_columns():
    for width, stride in ((640, 4), (641, 4), (320, 2), (7, 3), (1, 4), (5, 1)):
        cols = mirror_symmetric_columns(width, stride)
        assert np.array_equal(np.sort(width - 1 - cols), cols)
        assert cols.min() == 0 and cols.max() == width - 1
        gaps = np.diff(cols)
        # every stride-th column on each side; one gap across the centre of 1 to 2s − 1
        assert np.all(gaps >= 1) and np.count_nonzero(gaps != stride) <= 1
        assert gaps.max(initial=1) <= 2 * stride - 1
    assert np.array_equal(mirror_symmetric_columns(5, 1), np.arange(5))
    from cropsight.errors import InputError

    with pytest.raises(InputError):
        mirror_symmetric_columns(10, 0)
