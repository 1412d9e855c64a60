"""What the teaching notebooks share: example parts and lesson helpers.

- :mod:`~midsurf_lib.teaching.examples`: example parts found without the reader knowing
  where (the committed samples, or a shelled box built on the spot; real parts when present);
- :mod:`~midsurf_lib.teaching.lessons`: small helpers that keep notebook cells short
  (pair evidence, route faces, a quickly trained scorer, scratch folders, tables).

These were ``midsurf_lib.viz.examples`` and ``midsurf_lib.viz.lessons``; those paths
still import (they re-export these modules) so older notebooks keep working.
"""
