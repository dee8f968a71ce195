#!/usr/bin/env sh
# The recheck behind docs/testing.md's table, after `mutmut run --max-children 2` at daf222f: timed-out
# mutants rerun with their own tests, and survivors of each module against the tests written after
# the run (copy them into mutants/tests first). Verdicts go to mutants/recheck.json.
set -eu
R="python docs/scripts/mutation_scores.py --recheck --workers 2 --longest 1.0"
C="tests/test_cleaning.py::test_a_table_the_object_stands_on_is_removed_at_any_density"
$R --survivors-of scarp.geometry.cleaning.x_clean_cloud --survivors-of scarp.geometry.cleaning.x_statistical --extra "$C" --extra tests/test_cleaning.py::test_statistical_inliers_against_a_naive_reference --extra tests/test_cleaning.py::test_a_cloud_without_spacing_is_kept_whole_as_a_mask
$R --survivors-of scarp.geometry.registration --survivors-of scarp.geometry.transforms --extra tests/test_geometry.py
$R --survivors-of scarp.io --extra tests/test_io_details.py
$R --survivors-of scarp.metrics --extra tests/test_metric_files.py --extra tests/test_emd_reference.py --extra tests/test_conventions.py --extra tests/test_metrics.py
$R --survivors-of scarp.geometry.free_space --extra "tests/test_free_space.py::test_only_rays_within_reach_of_a_point_can_show_it_to_be_in_front" --extra "tests/test_free_space.py::test_points_behind_the_camera_and_views_without_evidence_contradict_nothing" --extra "tests/test_free_space.py::test_float32_clouds_are_judged_as_float64_ones"
# Written after the io survivors' recheck: their messages in full (remove the names' verdicts first).
$R --survivors-of scarp.io.formats --survivors-of scarp.io.cloud \
  --extra tests/test_io_details.py::test_format_and_point_messages_in_full \
  --extra tests/test_io_details.py::test_extras_of_another_length_are_refused_by_name
