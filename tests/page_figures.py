"""What a docs page prints: its generated blocks, their tables, and whether a printed figure
is a given value (the tests that pin a page's figures compare them with what the runs give)."""

from __future__ import annotations

import re
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1] / 'docs'


def page_block(page: str, name: str) -> str:
    """The text between the ``reproduce:<name>`` markers of ``docs/<page>``."""
    match = re.search(rf'<!-- reproduce:{name} begin -->(.*?)<!-- reproduce:{name} end -->',
                      (DOCS / page).read_text(), re.S)
    assert match, f'{page}: no block {name}'
    return match.group(1)


def table_rows(block: str) -> list[list[str]]:
    """The cells of the body rows of a block's tables (each header and its rule left out)."""
    lines = [line.strip() for line in block.splitlines()]

    def rule(line: str) -> bool:
        return line.startswith('|-') or line.startswith('|:-')

    return [[cell.strip() for cell in line.strip('|').split('|')]
            for index, line in enumerate(lines)
            if line.startswith('|') and not rule(line)
            and not (index + 1 < len(lines) and rule(lines[index + 1]))]


def states(printed: str, value: float, tolerance: float = 0.0, scale: float = 1.0) -> bool:
    """Whether ``printed`` is ``value`` x ``scale`` rounded to its last printed digit, with
    ``tolerance`` (the value's) of room for a value at a rounding boundary."""
    digits = len(printed.split('.')[1]) if '.' in printed else 0
    return abs(float(printed) - value * scale) <= 0.5 * 10.0 ** -digits + (tolerance + 1e-12) \
        * abs(scale)
