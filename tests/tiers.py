"""Which existing tests belong to the whole suite only (`make test-all`), and why.

`make test` is the fast tier: units, parsers, worlds, metrics, the VLM layer over its local
server, CLI contracts and one real-video end to end (the vision backend on the real sample,
`tests/perception/test_vision_backend.py::test_real_sample_all_six_actions_right`); under 5
minutes on an idle 2-core machine (``make test`` runs it on one pytest-xdist worker per core, a
test file on one worker). Everything that renders a scene, runs physics, replays a
perception regression or drives a browser runs in `make test-all` (and CI).

New tests mark themselves with ``@pytest.mark.slow``; this table marks the older ones in one place
(measured with ``pytest --durations=0``: each entry took more than ~5 s on an idle machine, or
belongs to one of the families above). An entry is a test file, or a test (node id without
parameters) in one.
"""

from __future__ import annotations

#: test file (relative to the repository root) → why it is slow-tier
SLOW_FILES: dict[str, str] = {
    "tests/perception/test_perception_rules.py": "rendered perception regressions (~2 min)",
    "tests/test_demo.py": "the whole demo: renders, tracks, scores (~1.5 min)",
    "tests/sim/test_sim_execute.py": "physics execution of programs (~50 s)",
    "tests/sim/test_sim_execute_cli.py": "physics execution through the CLI (~40 s)",
    "tests/sim/test_sim_video.py": "renders demonstration videos (~30 s)",
    "tests/video/test_skin_tracker.py": "skin tracker over rendered and real videos (~40 s)",
    "tests/bench/test_bench_run_kill.py": "kills and resumes a benchmark run (~25 s)",
}

#: test (file::name) → why it is slow-tier
SLOW_TESTS: dict[str, str] = {
    "tests/perception/test_vision_backend.py::test_rendered_synthetic_videos": "renders and tracks",
    "tests/perception/test_vision_backend.py::test_no_ground_truth_reaches_the_pipeline": "two full runs",
    "tests/bench/test_synth_sampler.py::test_paper_mix_with_150_tasks": "samples 150 tasks (~20 s)",
    "tests/bench/test_synth_sampler.py::test_same_seed_same_tasks": "samples twice (~7 s)",
    "tests/bench/test_synth_sampler.py::test_ids_levels_and_lengths": "samples many tasks",
    "tests/bench/test_synth_sampler.py::test_max_actions_stretches_level_three": "samples many tasks",
    "tests/bench/test_synth_sampler.py::test_initial_layout_in_published_frame": "samples many tasks",
    "tests/video/test_cli_keyframes.py::test_completion_options": "several keyframe runs (~8 s)",
    "tests/video/test_cli_keyframes.py::test_folder_of_frames_input": "writes and reads frames",
    "tests/video/test_cli_keyframes.py::test_speed_plot_marks_completion_frames": "keyframe run",
    "tests/video/test_cli_keyframes.py::test_tracker_options_reach_the_trackers": "keyframe runs",
    "tests/video/test_hands.py::test_auto_falls_back_to_the_skin_tracker_for_a_rendered_hand": "renders",
    "tests/video/test_plots.py::test_contact_sheet_reads_frames_it_was_not_given": "decodes a video",
    "tests/video/test_plots.py::test_thumbnails_from_the_tracking_pass_are_used": "tracks a video",
    "tests/perception/test_perception_units.py::test_tracking_the_real_sample": "tracks the real video",
    "tests/baselines/test_report_rows.py::test_report_has_a_row_per_method": "three method runs",
    "tests/sim/test_sim_kinematics.py::test_a_pose_just_in_front_of_the_base_needs_the_hand_to_lean": "IK sweep",
    "tests/baselines/test_cli_gpt4v.py::test_three_calls_five_frames_published_sampling": "MediaPipe pass (~18 s)",
    "tests/agent/test_cli_imitate.py::test_default_keyframes_from_hand_speed": "MediaPipe pass (~20 s)",
    "tests/test_progress.py::test_execute_reports_progress_into_a_log": "physics execution (~12 s)",
}
