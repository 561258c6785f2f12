"""Measured figures in the docs: each is generated, or labelled with its date and command.

A page (README.md, docs/**/*.md) prints a measured figure in one of two ways:

* inside a generated block, between the markers its measuring command writes (``reproduce``:
  ``<!-- reproduce:NAME begin -->`` ... ``<!-- reproduce:NAME end -->``; ``make bench``,
  ``make soak``, ``bench.kill_storm``: ``<!-- KIND:latest begin/end -->``;
  ``force_identification --docs``: ``<!-- force_identification results: begin/end -->``;
  ``scripts/generate_docs.py``: ``<!-- params:NODE -->`` ... ``<!-- /params:NODE -->``);
* outside, in a block (paragraph, list item with what is indented under it, table, code
  block) that carries a *label*: the word ``measured``, the date and, in backticks, the
  command, in one parenthesis - ``(measured 2026-12-24 16:43 UTC, `make soak`, ...)``,
  ``(about 25 s; measured 2026-12-12, `make build`)``, ``(`pytest ...`, ...; measured
  2026-12-12)`` - or as ``` `make soak` pinned (measured 2026-12-24 ...)``. A label also
  covers the table, code block or list that its block introduces (a block ending with ``:``).

A *figure* is a number of two or more significant digits (``0.03``, ``500`` and ``1000`` have
one: round settings and sizes) with a unit (``20.4 ms``, ``2.16 %``, ``1.4 x``), decimals, or
four or more digits (``145,036``; a bare 19xx or 20xx is a year). Numbers joined by ``/``,
``-``, ``..``, ``,``, ``and``, ``or``, ``to`` are one figure, its unit after the last
(``1.2 / 0.6 / 0.3 mm``). Not read: generated blocks, code spans, HTML comments, link targets,
dates and times, and in a code block a command line's words (only its ``# comment``) and
other lines' ``--option VALUE``, ``NAME=VALUE`` and paths. Not a measurement, mechanically:

* a number right after a reference word (``Fig. 4.5``, ``Table 4.2``, ``section 4.4.1``,
  ``issue 18``, ``Fast DDS 2.14``) or alone in parentheses (``(4.15)``, an equation);
* a threshold: right after ``<=``, ``>=``, ``<``, ``>`` or the word ``under``, ``over``,
  ``above``, ``below``, ``within``, ``most`` (at most), ``least``, ``target``, ``goal``,
  ``aim``, ``limit``, ``bound``;
* a quote or a default: ``paper``, ``paper's``, ``thesis``, ``thesis'``, ``stated``,
  ``printed``, ``published``, ``default`` among the three words before it;
* the current table quoted: a number printed in a generated block of the same page (the same
  text, or for three or more significant digits a block value rounded to the prose's digits);
* given on the page: every number in a ``<!-- given figures: 13.25 mA the rated current;
  ... -->`` comment (constants, settings, computed values; put it under the section's
  heading, with the reason);
* anywhere on ``docs/references.md`` (:data:`NOT_MEASURED_PAGES`).

``python tests/doc_figures.py`` prints what tests/core/test_doc_figures.py would report.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from datetime import date
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

#: Pages whose every number is quoted from the sources or is our reading of one.
NOT_MEASURED_PAGES = {'docs/references.md': "the sources' values and our readings of them"}

#: ``<!-- NAME begin -->`` / ``<!-- NAME end -->`` (also ``NAME: begin``), and the slash pairs
#: ``<!-- NAME -->`` / ``<!-- /NAME -->`` that scripts/generate_docs.py writes.
_BEGIN_END = re.compile(r'<!--\s*([A-Za-z0-9_.:-]+(?: [A-Za-z0-9_.-]+)?):?\s+(begin|end)\s*-->')
_SLASH = re.compile(r'<!--\s*(/?)((?:params:[A-Za-z0-9_.-]+)|ros2-verbs)\s*-->')
_GIVEN = re.compile(r'<!--\s*given figures:(.*?)-->', re.S)

_DATE = r'(?P<date>\d{4}-\d{2}-\d{2})\b'
_COMMAND = r'`(?P<command>[^`]+)`'
#: The three ways to write a label (the module's docstring).
LABELS = (re.compile(rf'(?:\(|[;,:]\s)measured {_DATE}[^()`]*{_COMMAND}'),
          re.compile(rf'\([^()]*{_COMMAND}[^()]*?[;,:]\s?measured {_DATE}'),
          re.compile(rf'{_COMMAND}[^`()]{{0,80}}\(measured {_DATE}'))

_UNITS = ('%', 'x', '×', 'ms', 'us', 'µs', 'ns', 'min', 's', 'kHz', 'Hz', 'kN', 'N', 'mm', 'um',
          'µm', 'cm', 'm', 'mA', 'uA', 'µA', 'A', 'mV', 'V', 'bar', 'kPa', 'MPa', 'Pa', 'kB', 'MB',
          'GB', 'MiB', 'B', 'deg', 'mrad', 'rad', 'kg', 'kgf', 'ohm', 'dB')
_UNIT = (r'(?:(?:1/s|1/m|s/m|rad/s|m/s|mm/s|kB/s|mA/V|A/V|V/V|V/N|m/A|N/m|kgf/mm|'
         r'N s/m|N m/rad|kg m\^2|mm\^2|m\^2|m\^3/s|m2)|'
         + '|'.join(sorted(map(re.escape, _UNITS), key=len, reverse=True)) + r')(?![\w/^])')
_NUM = (r'(?:\+-|[-+~])?(?:\d{1,3}(?:,\d{3})+|\d{1,3}(?: \d{3})+(?![\d.,])|\d+)(?:\.\d+)?'
        r'(?:[eE][+-]?\d+)?')
_SEP = r'(?:\s*(?:/|-|–|\.\.|,|\band\b|\bor\b|\bto\b)\s*)'
_GROUP = re.compile(rf'(?<![\w.^/\\#]){_NUM}(?:{_SEP}{_NUM})*'
                    rf'(?:\s*(?P<unit>{_UNIT})|(?![\w]|\.\d))')
_ONE_NUMBER = re.compile(_NUM)
_DATE_TIME = re.compile(r'\d{4}-\d{2}-\d{2}(?:T\d{2}:\d{2}(?::\d{2})?Z?)?|\b\d{1,2}:\d{2}\b')
_CODE_SPAN = re.compile(r'`[^`]*`')
_COMMENT = re.compile(r'<!--.*?-->', re.S)
_LINK_TARGET = re.compile(r'\]\([^)]*\)')
_URL = re.compile(r'https?://\S+')
#: A command's arguments in a code block: options with their value, NAME=VALUE, paths.
_ARGUMENT = re.compile(r'(?:^|\s)(?:--?[A-Za-z][\w-]*(?:[ =][^\s#]+)?|[^\s=#]+:?=\S*|\S*/\S*)')
#: The first word of a command line in a code block (its figures are its arguments; only its
#: ``# comment`` is read): an executable of the checkout, ``NAME=value``, ``$VAR`` or one of
#: these.
_COMMANDS = {'ros2', 'source', 'make', 'python', 'python3', 'colcon', 'export', 'rosdep', 'cd',
             'pip', 'sudo', 'apt', 'apt-get', 'git', 'pytest', 'nice', 'taskset'}

#: A reference (``Fig. 4.5``, ``Table 4.2``, ``section 4.4.1``) or a version (``Fast DDS 2.14``)
#: right before a number.
_REFERENCE = re.compile(r'\b(?:figs?|figures?|tables?|eqs?|equations?|sections?|ch|chapters?|'
                        r'items?|issues?|pages?|pp?|version|python|dds|ubuntu)\.?\s*\(?$', re.I)
_THRESHOLD_WORDS = {'under', 'over', 'above', 'below', 'within', 'most', 'least', 'target',
                    'targets', 'goal', 'aim', 'limit', 'bound'}
_THRESHOLD_SIGNS = ('<=', '>=', '<', '>', '≤', '≥')
_SOURCE_WORDS = {'paper', "paper's", 'papers', 'thesis', "thesis'", 'stated', 'printed',
                 'published', 'default', 'defaults'}


@dataclass(frozen=True)
class Finding:
    """One problem: where, the figure (or marker) and why."""

    path: str
    line: int
    text: str
    why: str

    def __str__(self) -> str:
        return f'{self.path}:{self.line}: {self.text!r}: {self.why}'


@dataclass
class _Block:
    kind: str            # 'paragraph', 'item', 'table', 'code', 'heading'
    first: int           # 1-based line number of its first line
    lines: list[str]

    @property
    def text(self) -> str:
        return '\n'.join(self.lines)


def significant_digits(number: str) -> int:
    """Significant digits of a printed number: ``0.03`` 1, ``500`` 1, ``0.00`` 2, ``20.0`` 3."""
    digits = re.sub(r'[eE].*', '', number).lstrip('+-~').replace(',', '').replace(' ', '')
    whole, _, fraction = digits.partition('.')
    if fraction:
        stripped = (whole + fraction).lstrip('0')
        return len(stripped) if stripped else len(fraction)
    return len(whole.strip('0')) or 1


def _numbers(group: str) -> list[str]:
    return [m.group() for m in _ONE_NUMBER.finditer(group)]


def _value(number: str) -> float:
    return float(number.replace('+-', '').lstrip('~').replace(',', '').replace(' ', ''))


def _is_figure(group: str, unit: str | None) -> bool:
    for number in _numbers(group):
        if significant_digits(number) < 2:
            continue
        plain = number.lstrip('+-~').replace(',', '').replace(' ', '')
        whole = plain.split('.')[0]
        if unit or '.' in plain or 'e' in plain.lower() or (
                len(whole) >= 4 and not (len(whole) == 4 and 1900 <= int(whole) < 2100)):
            return True  # (a bare 19xx or 20xx is a year)
    return False


def markers(text: str, path: str = '<page>') -> tuple[list[tuple[int, int, str]], list[Finding]]:
    """The generated blocks of a page as (begin line, end line, name), and what is wrong with
    its markers: a begin without its end, an end without its begin, a block inside another,
    a name used twice. Markers in code spans are text, not markers."""
    spans, problems, open_block, seen = [], [], None, set()
    for number, line in enumerate(text.split('\n'), 1):
        line = _CODE_SPAN.sub('', line)
        found = [(m.start(), m.group(1), m.group(2)) for m in _BEGIN_END.finditer(line)]
        found += [(m.start(), m.group(2), 'end' if m.group(1) else 'begin')
                  for m in _SLASH.finditer(line)]
        for _, name, side in sorted(found):
            if side == 'begin':
                if open_block is not None:
                    problems.append(Finding(path, number, name,
                                            f'begins inside the block {open_block[1]!r} '
                                            f'(line {open_block[0]})'))
                    continue
                if name in seen:
                    problems.append(Finding(path, number, name, 'a second block of this name'))
                seen.add(name)
                open_block = (number, name)
            elif open_block is None:
                problems.append(Finding(path, number, name, 'ends a block that never began'))
            elif open_block[1] != name:
                problems.append(Finding(path, number, name,
                                        f'ends the block {open_block[1]!r} (line '
                                        f'{open_block[0]}) under another name'))
                open_block = None
            else:
                spans.append((open_block[0], number, name))
                open_block = None
    if open_block is not None:
        problems.append(Finding(path, open_block[0], open_block[1], 'begins and never ends'))
    return spans, problems


def _blocks(lines: list[str], skip: set[int]) -> list[_Block]:
    """Paragraphs, top-level list items (with everything indented under them), tables, code
    blocks and headings of the lines not in ``skip`` (1-based); a skipped line ends a block."""
    blocks: list[_Block] = []
    current: _Block | None = None
    fence = None
    previous_blank = True
    for number, line in enumerate(lines, 1):
        if number in skip:
            current, previous_blank = None, True
            continue
        stripped = line.strip()
        if fence is None and re.fullmatch(r'<!--.*-->', stripped):
            continue  # a comment line (``given figures``) belongs to no block
        if fence is not None:
            current.lines.append(line)
            if stripped.startswith(fence):
                fence, current = None, None
            continue
        if stripped.startswith(('```', '~~~')):
            fence = stripped[:3]
            current = _Block('code', number, [line])
            blocks.append(current)
            previous_blank = False
            continue
        if not stripped:
            previous_blank = True
            if current is not None and current.kind != 'code':
                current = None
            continue
        indented = len(line) - len(line.lstrip(' '))
        if current is not None and current.kind == 'code' and indented < 4:
            current = None
        if current is None and indented >= 4 and previous_blank:
            current = _Block('code', number, [line])
            blocks.append(current)
        elif current is not None and current.kind == 'code':
            current.lines.append(line)
        elif stripped.startswith('#'):
            blocks.append(_Block('heading', number, [line]))
            current = None
        elif re.match(r'([-*+]|\d+\.)\s', line):
            current = _Block('item', number, [line])
            blocks.append(current)
        elif current is not None and current.kind == 'item' and (indented or not previous_blank):
            current.lines.append(line)
        elif stripped.startswith('|'):
            if current is None or current.kind != 'table':
                current = _Block('table', number, [])
                blocks.append(current)
            current.lines.append(line)
        elif current is not None and current.kind in ('paragraph', 'heading'):
            current.lines.append(line)
        else:
            current = _Block('paragraph', number, [line])
            blocks.append(current)
        previous_blank = False
    # A blank line inside a list item ends it only when the next line is not indented under it.
    merged: list[_Block] = []
    for block in blocks:
        if (merged and merged[-1].kind == 'item' and block.kind in ('paragraph', 'table', 'code')
                and block.lines[0].startswith('  ')
                and block.first == merged[-1].first + len(merged[-1].lines) + 1):
            merged[-1].lines += [''] + block.lines
        else:
            merged.append(block)
    return merged


def _blank(match: re.Match) -> str:
    """A match replaced by spaces (its newlines kept), so that offsets and lines stay."""
    return re.sub(r'[^\n]', ' ', match.group())


def _comment_of_command(line: str) -> str:
    """A code block's line, or of a command line only its ``# comment`` (the rest blanked)."""
    words = line.split()
    if not words or not (words[0] in _COMMANDS or words[0].startswith('$')
                         or re.match(r'[A-Za-z_]\w*=|(\./|install/|scripts/|/opt/)', words[0])):
        return line
    comment = line.find(' #')
    return ' ' * len(line) if comment < 0 else ' ' * comment + line[comment:]


def _clean(text: str, code: bool) -> str:
    text = _COMMENT.sub(_blank, text)
    if code:
        text = '\n'.join(_ARGUMENT.sub(lambda m: ' ' * len(m.group()), _comment_of_command(line))
                         for line in text.split('\n'))
    else:
        text = _CODE_SPAN.sub(lambda m: ' CODE'.ljust(len(m.group())), text)
    text = _LINK_TARGET.sub(lambda m: ']' + ' ' * (len(m.group()) - 1), text)
    text = _URL.sub(_blank, text)
    return _DATE_TIME.sub(_blank, text)


def _words_before(text: str, start: int, count: int) -> list[str]:
    before = text[max(0, start - 60):start]
    before = re.split(r'[.;!?]\s|(?<!paper)(?<!thesis):\s|\n\s*\n', before)[-1]
    words = [w.strip('()[]*_,|"').lower() for w in before.split()]
    return [w for w in words if w not in ('', 'the', 'a', 'about', 'its', 'of', 'is', '~', '+-')][
        -count:]


def _exempt(text: str, start: int, group: str) -> bool:
    """Whether the number group at ``start`` is a reference, a threshold or a quoted source."""
    before = text[max(0, start - 4):start].rstrip()
    if before.endswith(_THRESHOLD_SIGNS) or group.startswith(('<', '>')):
        return True
    if text[max(0, start - 1):start] == '(' and re.match(r'\d+\.\d+\)', text[start:]):
        return True  # (4.15): an equation of the source
    if _REFERENCE.search(text[max(0, start - 12):start]):
        return True
    last = _words_before(text, start, 3)
    if last and last[-1] in _THRESHOLD_WORDS:
        return True
    return any(word in _SOURCE_WORDS or word.rstrip(':') in _SOURCE_WORDS for word in last)


def _block_numbers(text: str) -> list[str]:
    return [n for m in _GROUP.finditer(_clean(text, code=False)) for n in _numbers(m.group())]


def _quotes(number: str, generated: list[str], values: list[float]) -> bool:
    """Whether ``number`` is printed in the page's generated blocks: the same text, or (for
    three or more significant digits) one of their values rounded to its digits."""
    plain = number.lstrip('+-~')
    if plain in generated:
        return True
    if significant_digits(number) < 3:
        return False
    digits = len(plain.split('.')[1]) if '.' in plain else 0
    target = abs(_value(number))
    return any(abs(abs(value) - target) <= 0.5 * 10.0 ** -digits + 1e-12 for value in values)


def given_figures(text: str) -> set[str]:
    """The numbers a page lists as given: every number in its ``<!-- given figures: ... -->``
    comments (``FIGURE why; FIGURE why; ...``)."""
    return {n.lstrip('+-~') for comment in _GIVEN.finditer(text)
            for match in _GROUP.finditer(comment.group(1)) for n in _numbers(match.group())}


def unlabelled_figures(text: str, path: str = '<page>') -> list[Finding]:
    """Every figure of ``text`` outside its generated blocks that no label covers."""
    if path in NOT_MEASURED_PAGES:
        return []
    lines = text.split('\n')
    spans, _ = markers(text, path)
    skip = {n for begin, end, _ in spans for n in range(begin, end + 1)}
    generated_text = '\n'.join('\n'.join(lines[begin:end - 1]) for begin, end, _ in spans)
    generated = [n.lstrip('+-~') for n in _block_numbers(generated_text)]
    values = [_value(n) for n in generated]
    given = given_figures(text)
    blocks = _blocks(lines, skip)
    covered_by_previous = False
    findings = []
    for index, block in enumerate(blocks):
        labelled = covered_by_previous or bool(labels(block.text))
        introduces = block.kind in ('paragraph', 'item') and block.text.rstrip().endswith(':')
        # A label before a list covers every item of it; a table or code block, just that one.
        if block.kind == 'item' and covered_by_previous and index + 1 < len(blocks) \
                and blocks[index + 1].kind == 'item':
            covered_by_previous = True
        else:
            covered_by_previous = labelled and introduces
        if labelled:
            continue
        cleaned = _clean(block.text, code=block.kind == 'code')
        for match in _GROUP.finditer(cleaned):
            group = match.group().strip()
            if not _is_figure(group, match.group('unit')) or _exempt(cleaned, match.start(),
                                                                    group):
                continue
            line_index = cleaned.count('\n', 0, match.start())
            if block.kind == 'table' and line_index == 0:
                continue  # a table's header
            numbers = [n for n in _numbers(group) if significant_digits(n) >= 2]
            if all(n.lstrip('+-~') in given or _quotes(n, generated, values) for n in numbers):
                continue
            findings.append(Finding(path, block.first + line_index, group,
                                    'a measured figure outside the generated blocks without a '
                                    "label '(measured YYYY-MM-DD, `command`)'"))
    return findings


def labels(text: str) -> list[tuple[str, str]]:
    """The labels in ``text`` (its whitespace taken as single spaces) as (date, command)."""
    text = ' '.join(text.split())
    return [(match['date'], match['command']) for pattern in LABELS
            for match in pattern.finditer(text)]


def label_problems(text: str, path: str = '<page>') -> list[Finding]:
    """Labels whose date is no date."""
    problems = []
    for day, _ in labels(text):
        try:
            date.fromisoformat(day)
        except ValueError:
            line = text[:text.find(day)].count('\n') + 1
            problems.append(Finding(path, line, day, "the label's date is no date"))
    return problems


def check(text: str, path: str = '<page>') -> list[Finding]:
    """Everything wrong with one page: its markers, its labels, its unlabelled figures."""
    return markers(text, path)[1] + label_problems(text, path) + unlabelled_figures(text, path)


def pages(repo: Path = REPO) -> list[Path]:
    """README.md and every page under docs/."""
    return [repo / 'README.md'] + sorted((repo / 'docs').glob('**/*.md'))


def check_repository(repo: Path = REPO) -> list[Finding]:
    return [finding for page in pages(repo)
            for finding in check(page.read_text(), str(page.relative_to(repo)))]


if __name__ == '__main__':
    found = check_repository()
    print('\n'.join(map(str, found)) or 'every figure is generated or labelled')
    sys.exit(1 if found else 0)
