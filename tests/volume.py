"""How many random cases the volume tests (fuzz, races) run: the suite's share, or the bench's.

``make test`` runs each at a fraction of its full volume, which proves the same property on
fewer draws; ``python -m bench.volume`` (part of ``make bench``) runs the same tests with
``HYDRAULIC_TEST_VOLUME=bench`` at full volume and fails when any of them does.
"""

from __future__ import annotations

import os

VARIABLE = 'HYDRAULIC_TEST_VOLUME'
BENCH = os.environ.get(VARIABLE) == 'bench'


def volume(suite: int, bench: int) -> int:
    """``bench`` under the bench's setting, else ``suite``."""
    return bench if BENCH else suite
