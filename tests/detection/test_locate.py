"""Object localisation on synthetic frames with a known object rectangle."""

import numpy as np
import pytest

from wbtm.detection.locate import (
    LocateSpec,
    appeared_regions,
    background_depth,
    locate_forgotten,
    locate_object,
    mean_lab,
    superpixels,
)
from wbtm.eval.metrics import box_iou

RED, BLUE = (200, 30, 30), (30, 40, 200)
TRUTH = (60, 40, 100, 80)  # the red object, x0 y0 x1 y1


def scene(seed=0, h=120, w=160):
    """Grey noisy background, the red object at TRUTH, a blue box touching its right side and a
    red distractor far away in the top-left corner."""
    rng = np.random.default_rng(seed)
    img = np.clip(rng.normal(120, 6, (h, w, 3)), 0, 255)
    img[40:80, 60:100] = RED
    img[40:80, 100:130] = BLUE
    img[5:25, 5:25] = RED
    img += rng.normal(0, 4, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def red_patch(seed=1):
    rng = np.random.default_rng(seed)
    return np.clip(rng.normal(RED, 5, (12, 12, 3)), 0, 255).astype(np.uint8)


@pytest.mark.parametrize("method", ["slic", "felzenszwalb"])
def test_locates_the_object_from_a_shifted_query_box(method):
    # The query box is off by 5 px; the reference crop says "red". The blue box is inside the
    # search region but the wrong colour; the red distractor is the right colour but far away.
    box = locate_object(scene(), (55, 45, 95, 85), reference_patch=red_patch(),
                        spec=LocateSpec(method=method))
    assert box is not None
    assert box_iou(box, TRUTH) > 0.85, box
    assert box[2] <= 102 and box[0] >= 55  # neither the blue box nor the distractor


def test_query_patch_alone_gives_the_appearance():
    img = scene()
    crop = img[45:75, 65:95]  # the object as seen in the query
    box = locate_object(img, (50, 35, 95, 85), query_patch=crop)
    assert box_iou(box, TRUTH) > 0.85, box


def test_without_crops_snaps_the_box_to_superpixels():
    # No appearance: superpixels at least half inside the box are kept; the box equals the
    # object, so the result follows the object's edges (up to superpixels straddling an edge:
    # measured IoU 0.83 with SLIC here, hence the looser bound).
    box = locate_object(scene(), TRUTH)
    assert box_iou(box, TRUTH) > 0.75, box
    assert box_iou(box, (0, 0, 160, 120)) < 0.2  # not the whole frame


def test_reference_box_used_when_the_query_has_none():
    box = locate_object(scene(), None, reference_box=(58, 42, 98, 82),
                        reference_patch=red_patch())
    assert box_iou(box, TRUTH) > 0.85, box
    assert locate_object(scene(), None) is None
    assert locate_object(scene(), (np.nan, 0, 1, 1)) is None


def test_downscaled_segmentation_returns_original_pixels():
    # The same scene at 4x: segmented at max_side 160 (a quarter), boxed in full-size pixels.
    big = np.repeat(np.repeat(scene(), 4, axis=0), 4, axis=1)
    truth = tuple(4 * v for v in TRUTH)
    box = locate_object(big, (220, 180, 380, 340), reference_patch=red_patch(),
                        spec=LocateSpec(max_side=160))
    assert box_iou(box, truth) > 0.85, box


def test_no_colour_match_falls_back_to_the_box_rule():
    # A green crop matches nothing within the threshold: the crops are ignored and the
    # superpixels mostly inside the query box are kept, so the result stays near the query box
    # (and is the same as passing no crop at all).
    green = np.full((5, 5, 3), (30, 200, 30), np.uint8)
    query = (55, 45, 95, 85)
    box = locate_object(scene(), query, reference_patch=green)
    assert box == locate_object(scene(), query)
    assert box_iou(box, query) > 0.6, box


def test_tiny_box_falls_back_to_the_superpixel_under_its_centre():
    # A 2x2 box inside the object: no superpixel is half inside it -> the one under its centre.
    box = locate_object(scene(), (79, 59, 81, 61))
    assert box is not None and box[0] <= 79 and box[2] >= 81 and box_iou(box, TRUTH) > 0.0


def test_method_none_returns_the_query_box():
    spec = LocateSpec(method="none")
    assert locate_object(scene(), (55, 45, 95, 85), spec=spec) == (55.0, 45.0, 95.0, 85.0)
    assert locate_object(scene(), None, reference_box=(1, 2, 3, 4), spec=spec) == (1, 2, 3, 4)
    assert superpixels(scene(), spec).max() == 0


def test_helpers_and_validation():
    labels = superpixels(scene(), LocateSpec(n_segments=50))
    assert labels.shape == (120, 160) and labels.min() == 0
    np.testing.assert_allclose(mean_lab(np.full((2, 2, 3), 255, np.uint8)), [100, 0, 0], atol=1e-2)
    with pytest.raises(ValueError, match="RGB"):
        locate_object(np.zeros((4, 4)), (0, 0, 1, 1))
    with pytest.raises(ValueError, match="uint8"):
        locate_object(np.zeros((4, 4, 3)), (0, 0, 1, 1))
    with pytest.raises(ValueError, match="method"):
        LocateSpec(method="watershed")


# ---------------------------------------------------------------- what appeared (depth change)

def flat_camera(w=64, h=48):
    """Depth and colour the same pinhole, no depth-to-colour offset: a depth pixel (u, v)
    projects to colour pixel (u, v), so region boxes can be read off the pixel grid."""
    from wbtm.data.camera import Intrinsics, KinectCamera

    lens = Intrinsics(50.0, 50.0, (w - 1) / 2, (h - 1) / 2, w, h)
    return KinectCamera(depth=lens, color=lens, translation=(0.0, 0.0, 0.0))


def wall(seed=0, h=48, w=64, mm=3000):
    rng = np.random.default_rng(seed)
    return (mm + rng.normal(0, 8, (h, w))).astype(np.uint16)


def test_background_is_the_median_of_valid_depths():
    a = np.array([[0, 1000, 0]], np.uint16)
    b = np.array([[3000, 1010, 0]], np.uint16)
    c = np.array([[3000, 0, 0]], np.uint16)
    person = np.array([[900, 900, 0]], np.uint16)  # in front for one frame of four
    assert background_depth([a, b, c]).tolist() == [[3000, 1005, 0]]
    assert background_depth([b, c, b, person]).tolist() == [[3000, 1010, 0]]
    with pytest.raises(ValueError, match="no depth frame"):
        background_depth([])


def test_an_object_that_appeared_is_boxed_in_colour_pixels():
    cam = flat_camera()
    bg, cur = wall(0), wall(1)
    cur[20:30, 10:22] = 2500  # 50 cm in front of the wall
    (region,) = appeared_regions(bg, cur, cam, None)
    assert region == ((10.0, 20.0, 22.0, 30.0), 120)


def test_people_borders_recessions_and_noise_never_count():
    cam = flat_camera()
    bg, cur = wall(0), wall(1)
    cur[20:30, 10:22] = 2500          # the object, 120 pixels
    cur[5:16, 40:52] = 2000           # the person, 132 pixels, joints down its middle
    cur[30:40, 40:50] = 3500          # something left: depth grew
    cur[40:48, 25:35] = 2000          # someone walking out at the bottom edge
    cur[2:4, 2:4] = 2000              # 2 x 2 speckle: gone after the opening
    cur[25, 30:40] = 0                # no reading now
    bg[10:16, 28:36] = 0              # no reading then
    cur[10:16, 28:36] = 1000
    rows = np.arange(5, 16, dtype=np.float64)
    spine = cam.depth.unproject(np.full(rows.size, 45.5), rows, np.full(rows.size, 2.0))
    people = np.vstack([spine, np.full((1, 3), np.nan)])  # untracked joints are NaN
    assert appeared_regions(bg, cur, cam, people) == [((10.0, 20.0, 22.0, 30.0), 120)]
    # without joints the person counts, largest first
    assert appeared_regions(bg, cur, cam, None) == [((40.0, 5.0, 52.0, 16.0), 132),
                                                    ((10.0, 20.0, 22.0, 30.0), 120)]
    assert appeared_regions(bg, cur, cam, None, LocateSpec(change_min_px=121)) == \
        [((40.0, 5.0, 52.0, 16.0), 132)]
    assert appeared_regions(bg, cur, cam, people, LocateSpec(change_depth_m=0.6)) == []
    assert appeared_regions(bg, wall(2), cam, None) == []  # sensor noise only
    with pytest.raises(ValueError, match="camera expects"):
        appeared_regions(bg[:10], cur, cam, None)


def test_locate_forgotten_prefers_what_appeared_and_falls_back_to_superpixels():
    img = scene()
    shifted = (70, 50, 110, 90)
    region = ((61.0, 41.0, 99.0, 79.0), 500)
    assert locate_forgotten(img, shifted, appeared=[region]) == ((61.0, 41.0, 99.0, 79.0),
                                                                   "depth_change")
    paper = locate_object(img, shifted, reference_patch=red_patch())
    assert locate_forgotten(img, shifted, reference_patch=red_patch()) == (paper, "superpixels")
    assert locate_forgotten(img, shifted, reference_patch=red_patch(), appeared=[region],
                            spec=LocateSpec(change=False)) == (paper, "superpixels")
    assert locate_forgotten(img, None, appeared=[]) == (None, None)


@pytest.mark.parametrize("bad", [{"background_frames": 0}, {"change_depth_m": 0.0},
                                 {"change_person_m": -0.1}, {"change_min_px": 0}])
def test_change_settings_are_validated(bad):
    with pytest.raises(ValueError, match="background_frames"):
        LocateSpec(**bad)
