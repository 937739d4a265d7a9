"""Baselines under LongVIL's harness: the same VLM, request cache, cost accounting, outputs and
metrics (``longvil imitate --method M``, ``longvil bench run --method M``).

* ``seedo`` — SeeDo, "VLM See, Robot Do" (Wang et al. 2024): :mod:`longvil.baselines.seedo`.
* ``gpt4v`` — GPT-4V for Robotics (Wake et al. 2023): :mod:`longvil.baselines.gpt4v`.

Both are re-implemented from the methods' published descriptions; docs/baselines.md (and the
README) list where they differ from the originals.  They are registered by name in
:mod:`longvil.methods` and imported only when asked for.
"""
