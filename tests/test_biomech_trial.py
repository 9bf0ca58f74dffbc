"""analyse_trial end to end: result shape, determinism, subject handling, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gaitsym.biomech.c3d import read_c3d
from gaitsym.biomech.markersets import load_marker_set
from gaitsym.biomech.subject import load_subject, subject_from_vsk
from gaitsym.biomech.trial import CURVE_COLUMNS, analyse_trial
from gaitsym.errors import InputError
from tests.shared import need

MARKERSETS = Path(__file__).resolve().parents[1] / "gaitsym" / "biomech" / "marker_set_files"


@pytest.mark.needs_shared
def test_result_shape_and_determinism():
    path = need("biomechzoo/HC002D06.c3d")
    a, b = analyse_trial(path), analyse_trial(path)
    cur = a.curves
    assert list(cur.columns) == CURVE_COLUMNS
    assert len(cur) == 2 * a.n_frames and set(cur.side) == {"left", "right"}
    np.testing.assert_allclose(cur.time_s[: a.n_frames], np.arange(a.n_frames) / 100.0)
    pd.testing.assert_frame_equal(cur, b.curves)
    pd.testing.assert_frame_equal(a.to_pandas(), b.to_pandas())
    pd.testing.assert_frame_equal(a.strides, b.strides)
    d = a.to_dict()
    assert d["body_mass_kg"] == pytest.approx(32.1, abs=1e-3) and len(d["summary"]) == 2


@pytest.mark.needs_shared
def test_subject_file_and_mass_override(tmp_path):
    path = need("biomechzoo/HC002D06.c3d")
    toml = tmp_path / "s.toml"
    toml.write_text(
        'id = "HC002D"\nbody_mass_kg = 64.2\nheight_m = 1.45\nimpaired_side = "left"\n'
        "marker_diameter_mm = 10.0\ninter_asis_distance_mm = 159.0\n"
        "[left]\nleg_length_mm = 740.0\nknee_width_mm = 83.0\nankle_width_mm = 62.0\n"
        "[right]\nleg_length_mm = 740.0\nknee_width_mm = 84.0\nankle_width_mm = 62.0\n"
    )
    subj = load_subject(toml)
    base = analyse_trial(path)
    res = analyse_trial(path, subject=subj)
    assert res.body_mass_kg == 64.2 and res.subject.impaired_side == "left"
    # same anthropometrics as the file: same angles
    pd.testing.assert_series_equal(base.curves.hip_flexion_deg, res.curves.hip_flexion_deg)
    over = analyse_trial(path, subject=subj, body_mass_kg=50.0)
    assert over.body_mass_kg == 50.0
    # moments in N m/kg: the segment terms scale with mass, the GRF part does not
    assert not np.allclose(
        np.nan_to_num(over.curves.hip_flexion_moment_nm_per_kg),
        np.nan_to_num(res.curves.hip_flexion_moment_nm_per_kg),
    )


def test_bad_subject_files(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('id = "x"\nbody_mass_kg = -3\n')
    with pytest.raises(InputError, match="body_mass_kg must be > 0"):
        load_subject(bad)
    bad.write_text('id = "x"\nweight = 3\n')
    with pytest.raises(InputError, match="unknown key"):
        load_subject(bad)
    bad.write_text("id = \n")
    with pytest.raises(InputError, match="not valid TOML"):
        load_subject(bad)


@pytest.mark.needs_shared
def test_vsk_reader_matches_the_c3d_processing_values():
    vsk = subject_from_vsk(need("pyCGM/Test.vsk"))
    proc = read_c3d(need("pyCGM/Movement_trial.c3d")).subject
    assert vsk.body_mass_kg == proc["Bodymass"]
    assert vsk.left.leg_length_mm == proc["LLegLength"]
    assert vsk.right.knee_width_mm == proc["RKneeWidth"]
    assert vsk.inter_asis_distance_mm == proc["InterAsisDistance"]


@pytest.mark.needs_shared
def test_missing_mass_is_asked_for(tmp_path):
    import ezc3d

    c = ezc3d.c3d(str(need("biomechzoo/HC002D06.c3d")))
    c["parameters"]["PROCESSING"]["Bodymass"]["value"] = np.array([0.0])
    out = tmp_path / "nomass.c3d"
    c.write(str(out))
    res = analyse_trial(out)  # degrade: kinematics out, moments NaN, a warning
    assert res.body_mass_kg is None and res.curves.hip_flexion_moment_nm_per_kg.isna().all()
    assert res.strides.usable.sum() == 4 and not res.strides.kinetics_usable.any()
    assert [w for w in res.warnings if "body mass unknown" in w and "moments not computed" in w]
    assert analyse_trial(out, body_mass_kg=32.1).body_mass_kg == 32.1


@pytest.mark.needs_shared
def test_missing_anthropometrics_named(tmp_path):
    import ezc3d

    c = ezc3d.c3d(str(need("biomechzoo/HC002D06.c3d")))
    c["parameters"]["PROCESSING"]["LKneeWidth"]["value"] = np.array([0.0])
    out = tmp_path / "noknee.c3d"
    c.write(str(out))
    with pytest.raises(InputError, match=r"left knee width \(mm\) is unknown"):
        analyse_trial(out)


@pytest.mark.needs_shared
def test_marker_set_mapping(tmp_path):
    """A renamed-label file analysed through a mapping file gives the same result."""
    import ezc3d

    src = need("biomechzoo/HC002D06.c3d")
    c = ezc3d.c3d(str(src))
    names = {
        "LASI": "L.ASIS",
        "RASI": "R.ASIS",
        "SACR": "V.Sacral",
        "LTHI": "L.Thigh",
        "LKNE": "L.Knee",
        "LTIB": "L.Shank",
        "LANK": "L.Ankle",
        "LHEE": "L.Heel",
        "LTOE": "L.Toe",
        "RTHI": "R.Thigh",
        "RKNE": "R.Knee",
        "RTIB": "R.Shank",
        "RANK": "R.Ankle",
        "RHEE": "R.Heel",
        "RTOE": "R.Toe",
    }
    labels = list(c["parameters"]["POINT"]["LABELS"]["value"])
    c["parameters"]["POINT"]["LABELS"]["value"] = [names.get(x.strip(), x) for x in labels]
    out = tmp_path / "hh.c3d"
    c.write(str(out))
    with pytest.raises(InputError, match="needs marker"):
        analyse_trial(out)
    mset = load_marker_set(MARKERSETS / "helen_hayes.toml")
    res = analyse_trial(out, marker_set=mset)
    ref = analyse_trial(src)
    pd.testing.assert_frame_equal(res.curves, ref.curves)


@pytest.mark.needs_shared
def test_without_plates_events_are_kinematic_and_moments_nan():
    import dataclasses

    trial = read_c3d(need("biomechzoo/HC002D06.c3d"))
    res = analyse_trial(dataclasses.replace(trial, plates=()))
    assert set(res.events.source) == {"kinematic"}
    assert res.curves.hip_flexion_moment_nm_per_kg.isna().all()
    assert res.strides.usable.sum() == 4 and not res.strides.kinetics_usable.any()


@pytest.mark.needs_shared
def test_y_up_lab_frame_is_refused():
    import dataclasses

    trial = read_c3d(need("biomechzoo/HC002D06.c3d"))
    swap = trial.points[:, :, [0, 2, 1]].copy()  # y <-> z: a y-up lab
    swap[:, :, 2] *= -1.0
    with pytest.raises(InputError, match="z-up global frame"):
        analyse_trial(dataclasses.replace(trial, points=swap))


@pytest.mark.needs_shared
def test_cluster_marker_set_with_stored_joint_centres():
    """OpenSim's walking2.c3d (cluster markers, stored LHJC/LKJC/LAJC, no subject data)."""
    path = need("opensim-core/walking2.c3d")
    mset = load_marker_set(MARKERSETS / "cast_clusters.toml")
    res = analyse_trial(path, marker_set=mset, joint_centres="file")
    assert any("body mass unknown" in w for w in res.warnings)
    assert res.curves.hip_flexion_moment_nm_per_kg.isna().all()
    res = analyse_trial(path, marker_set=mset, joint_centres="file", body_mass_kg=72.0)
    flex = res.curves.hip_flexion_deg
    assert flex.notna().sum() > 400 and flex.max() < 70 and flex.min() > -30
    assert res.strides.usable.any()


def test_shipped_marker_sets_by_name():
    from gaitsym.biomech.markersets import shipped_marker_sets

    assert {"helen_hayes", "cast_clusters"} <= set(shipped_marker_sets())
    assert load_marker_set("helen_hayes").label("SACR") == "V.Sacral"
    with pytest.raises(InputError, match="not found"):
        load_marker_set("no_such_set")
