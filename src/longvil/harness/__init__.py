"""The harness every method runs in — LongVIL's pipeline and the baselines alike.

One place for what a method needs around its own logic, below :mod:`longvil.agent`,
:mod:`longvil.baselines` and :mod:`longvil.perception` (none of which it imports):

* :mod:`longvil.harness.frames` — frame access (:class:`FrameSource`, :func:`open_frames`,
  :class:`SharedFrames`), the video's fingerprint, the object-list check;
* :mod:`longvil.harness.models` — the model every method asks (:func:`open_vlm`,
  :func:`build_vlm`, the request cache);
* :mod:`longvil.harness.records` — the one record of a model call (:class:`CallRecord`) and the
  one usage summary (:func:`summarize_calls`);
* :mod:`longvil.harness.outputs` — the one writer of a run's files (``Result.json``,
  ``trace.json``, ...; :func:`write_run_files`);
* :mod:`longvil.harness.report` — a run's ``report.html`` (:func:`write_report`).
* :mod:`longvil.harness.pictures` — pictures of the frames a model was shown (:func:`tile_sheet`).
"""
