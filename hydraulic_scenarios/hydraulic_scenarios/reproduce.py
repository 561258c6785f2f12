"""``reproduce``: run one source's reproduction runs, then rewrite its doc blocks from them.

``ros2 run hydraulic_scenarios reproduce <source> [--out DIR] [--docs DIR] [--render-only]``

A *source* is a module ``hydraulic_scenarios.reproduction.<source>``, named after its page
``docs/reproduction/<source>.md``. It exposes

* ``RUNS``: a list of command lines, each a list of strings whose first element is an
  executable of hydraulic_scenarios (run as ``ros2 run hydraulic_scenarios <exe>`` would be:
  :func:`~hydraulic_scenarios.launch_free.executable_command`); ``{out}`` in any argument is
  replaced by the output directory (default ``out/reproduction/<source>``);
* ``render(out_dir: pathlib.Path) -> dict[str, str]``: markdown blocks by name, computed from
  the runs' ``metrics.json`` files only.

The driver runs ``RUNS`` in order (stopping with a one-line error at the first run that fails),
then replaces, in the page, everything between ``<!-- reproduce:NAME begin -->`` and
``<!-- reproduce:NAME end -->`` by the block ``NAME``; a rendered block without its markers, or
markers without a rendered block, is an error and leaves the page as it was. The page is
written atomically. ``--render-only`` skips the runs and re-renders from the existing ones.

The pages are not installed (a package installed by apt has no ``docs/``): ``--docs`` defaults
to ``docs/reproduction`` of the source checkout this is run from (the current directory or one
above it, or the checkout the package was built from), and must be given otherwise.
"""

from __future__ import annotations

import importlib
import os
import pkgutil
import re
import shlex
import signal
import subprocess
import sys
from pathlib import Path
from types import ModuleType
from typing import Callable, Sequence

from hydraulic_common.core.atomic_file import write_atomically
from hydraulic_common.core.cli import ArgumentParser, fail
from hydraulic_scenarios.processes import interruptible

__all__ = ['ReproduceError', 'known_sources', 'load_source', 'command_line', 'run_all',
           'rewrite_blocks', 'find_docs_dir', 'main']

PACKAGE = 'hydraulic_scenarios'
REPRODUCTION_PACKAGE = 'hydraulic_scenarios.reproduction'
_MARKER = re.compile(r'<!-- reproduce:([A-Za-z0-9_.-]+) (begin|end) -->')
_SOURCE_NAME = re.compile(r'[a-z][a-z0-9_]*')


class ReproduceError(RuntimeError):
    """What the driver could not do, as one line."""


def known_sources() -> list[str]:
    package = importlib.import_module(REPRODUCTION_PACKAGE)
    return sorted(info.name for info in pkgutil.iter_modules(package.__path__)
                  if not info.name.startswith('_'))


def load_source(source: str) -> ModuleType:
    """The module of ``source``, checked for ``RUNS`` and ``render``."""
    known = ', '.join(known_sources()) or 'none'
    if not _SOURCE_NAME.fullmatch(source):
        raise ReproduceError(f'unknown source {source!r}; known: {known}')
    name = f'{REPRODUCTION_PACKAGE}.{source}'
    try:
        module = importlib.import_module(name)
    except ModuleNotFoundError as error:
        if error.name == name:
            raise ReproduceError(f'unknown source {source!r}; known: {known}') from None
        raise
    runs = getattr(module, 'RUNS', None)
    if not isinstance(runs, (list, tuple)) or not all(
            isinstance(run, (list, tuple)) and run and all(isinstance(a, str) for a in run)
            for run in runs):
        raise ReproduceError(f'{name}.RUNS must be a list of non-empty lists of strings')
    if not callable(getattr(module, 'render', None)):
        raise ReproduceError(f'{name} has no render(out_dir)')
    return module


def command_line(run: Sequence[str], out_dir: Path,
                 resolve: Callable[[str, str], list[str]] | None = None) -> list[str]:
    """``run`` with ``{out}`` substituted and its executable resolved as ``ros2 run`` would."""
    if resolve is None:
        from hydraulic_scenarios.launch_free import executable_command as resolve
    arguments = [argument.replace('{out}', str(out_dir)) for argument in run]
    return list(resolve(PACKAGE, arguments[0])) + arguments[1:]


def run_all(runs: Sequence[Sequence[str]], out_dir: Path,
            resolve: Callable[[str, str], list[str]] | None = None, stream=sys.stderr) -> None:
    """Run each command in order; raise :class:`ReproduceError` at the first that fails."""
    from hydraulic_scenarios.launch_free import LaunchError, child_environment
    total = len(runs)
    for index, run in enumerate(runs, 1):
        shown = shlex.join(arg.replace('{out}', str(out_dir)) for arg in run)
        print(f'reproduce: run {index}/{total}: {shown}', file=stream, flush=True)
        try:
            command = command_line(run, out_dir, resolve)
        except LaunchError as error:
            raise ReproduceError(f'run {index}/{total} ({run[0]}): {error}') from None
        code = _run_in_own_group(command, child_environment(), index, total)
        if code != 0:
            raise ReproduceError(f'run {index}/{total} failed with exit code {code}: {shown}')


def _run_in_own_group(command: list[str], env: dict[str, str], index: int, total: int) -> int:
    """Run ``command`` in a process group of its own; if this process is interrupted (Ctrl-C,
    SIGTERM), the whole group is stopped too (``ros2 run`` does not pass SIGTERM on)."""
    try:
        child = subprocess.Popen(command, env=env, start_new_session=True)
    except OSError as error:
        raise ReproduceError(f'run {index}/{total} could not start: {error}') from None
    try:
        return child.wait()
    finally:
        if child.poll() is None:
            for sig, grace_s in ((signal.SIGINT, 10.0), (signal.SIGKILL, 5.0)):
                try:
                    os.killpg(child.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    child.wait(grace_s)
                    break
                except subprocess.TimeoutExpired:
                    continue


def rewrite_blocks(text: str, blocks: dict[str, str], kind: str = 'reproduce') -> str:
    """``text`` with every block marked ``<!-- KIND:NAME begin -->`` ... ``<!-- KIND:NAME end
    -->`` replaced; the names of both sides must agree. Blocks of other kinds (another command
    writes them: ``make bench``, ``make soak``) are left alone."""
    marker = _MARKER if kind == 'reproduce' else re.compile(
        rf'<!-- {re.escape(kind)}:([A-Za-z0-9_.-]+) (begin|end) -->')
    spans: dict[str, list[tuple[str, re.Match]]] = {}
    for match in marker.finditer(text):
        spans.setdefault(match.group(1), []).append((match.group(2), match))
    for name, found in spans.items():
        kinds = [kind for kind, _ in found]
        if kinds != ['begin', 'end']:
            raise ReproduceError(f'block {name!r}: need one begin marker followed by one end '
                                 f'marker, found {" ".join(kinds)}')
    missing = sorted(set(blocks) - set(spans))
    if missing:
        raise ReproduceError(f'rendered block(s) without markers in the page: '
                             f'{", ".join(missing)}')
    unrendered = sorted(set(spans) - set(blocks))
    if unrendered:
        raise ReproduceError(f'marker(s) without a rendered block: {", ".join(unrendered)}')
    ordered = sorted(spans.items(), key=lambda item: item[1][0][1].start())
    pieces, position = [], 0
    for index, (name, ((_, begin), (_, end))) in enumerate(ordered):
        if begin.start() < position or (index + 1 < len(ordered)
                                        and ordered[index + 1][1][0][1].start() < end.end()):
            raise ReproduceError(f'block {name!r} overlaps another block')
        block = blocks[name]
        if not isinstance(block, str):
            raise ReproduceError(f'block {name!r} is not a string')
        pieces += [text[position:begin.end()], '\n', block.strip('\n'), '\n']
        position = end.start()
    pieces.append(text[position:])
    return ''.join(pieces)


def find_docs_dir(start: Path | None = None) -> Path | None:
    """``docs/reproduction`` of the checkout at or above ``start`` (default: the current
    directory), else of the checkout this module was built from; None outside a checkout."""
    here = (start or Path.cwd()).resolve()
    module = Path(__file__).resolve()
    for candidate in [here, *here.parents, *module.parents]:
        docs = candidate / 'docs' / 'reproduction'
        if docs.is_dir() and (candidate / PACKAGE / 'package.xml').is_file():
            return docs
    return None


def reproduce(source: str, out_dir: Path, docs_dir: Path, render_only: bool = False,
              resolve: Callable[[str, str], list[str]] | None = None) -> Path:
    """Run (unless ``render_only``), render and rewrite; the page's path."""
    module = load_source(source)
    page = docs_dir / f'{source}.md'
    if not page.is_file():
        raise ReproduceError(f'no page {page}')
    if not render_only:
        run_all(module.RUNS, out_dir, resolve)
    try:
        blocks = module.render(out_dir)
    except (OSError, KeyError, ValueError) as error:
        hint = ' (run without --render-only first?)' if render_only else ''
        raise ReproduceError(f'render from {out_dir} failed: {type(error).__name__}: '
                             f'{error}{hint}') from None
    if not isinstance(blocks, dict):
        raise ReproduceError(f'{source}.render() must return a dict of blocks')
    text = page.read_text()
    new = rewrite_blocks(text, blocks)
    if new != text:
        write_atomically(page, new)
    return page


@interruptible('reproduce', 'the page was left as it was')
def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog='reproduce', description=__doc__.split('\n\n')[0])
    parser.add_argument('source', help='source to reproduce (the name of its page in '
                                       'docs/reproduction/, e.g. conrad_jensen)')
    parser.add_argument('--out', type=Path, default=None,
                        help='output directory of the runs (default out/reproduction/<source>)')
    parser.add_argument('--docs', type=Path, default=None,
                        help='directory of the pages (default: docs/reproduction of the '
                             'checkout run from; required outside a checkout)')
    parser.add_argument('--render-only', action='store_true',
                        help='re-render the blocks from existing runs, run nothing')
    args = parser.parse_args(argv)
    docs = args.docs or find_docs_dir()
    if docs is None:
        fail('reproduce', 'not run from a source checkout: pass --docs DIR (the directory '
                          'holding <source>.md)')
    if not docs.is_dir():
        fail('reproduce', f'--docs {docs} is not a directory')
    out = args.out or Path('out/reproduction') / args.source
    # Ctrl-C and SIGTERM end the runs alike: their process groups are stopped, not orphaned.
    try:
        page = reproduce(args.source, out, docs, args.render_only)
    except ReproduceError as error:
        fail('reproduce', str(error))
    print(f'reproduce: rewrote the blocks of {page} from {out}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
