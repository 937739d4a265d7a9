"""Video in, keyframes out: decoding and encoding (:mod:`.io`), hand tracking (:mod:`.hands`),
keyframe extraction and completion (:mod:`.keyframes`) and the pictures of both (:mod:`.plots`).

Nothing heavy is imported here, so ``import longvil.video`` stays cheap; import the submodules.
"""
