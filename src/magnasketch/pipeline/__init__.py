"""``magnasketch draw`` as a library call: strokes -> plan -> optimise -> fly -> report.

Every stage writes its file into the output folder. A small cache file (``.stages.json``) records, per
stage, a key hashed from the stage's inputs (the input file's bytes or the spec string, the settings
the stage reads, the upstream stage's key); a re-run with an unchanged key and its file present
reuses the file and says so.

- :mod:`~magnasketch.pipeline.draw`: :func:`run_draw`, the driver running the stages in order
- :mod:`~magnasketch.pipeline.stages`: one function per stage (strokes, plan, optimise, setpoints,
  flight, report)
- :mod:`~magnasketch.pipeline.cache`: the stage keys and their cache file
"""

from magnasketch.pipeline.cache import CACHE, StageCache, input_fingerprint, stage_key
from magnasketch.pipeline.draw import DrawResult, run_draw

__all__ = ["CACHE", "DrawResult", "StageCache", "input_fingerprint", "run_draw", "stage_key"]
