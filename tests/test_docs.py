"""The README and docs/ say what is there: the README's commands are Makefile targets (the
two it leads with set themselves up), every relative link of README.md and docs/*.md
points at a file that exists (and, into a page, at one of its headings), every figure
under docs/ is shown by a page that says where it came from, and no page reads as a lab
notebook. No simulation."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / 'README.md'
PAGES = [README, *sorted((ROOT / 'docs').glob('*.md'))]
LINK = re.compile(r'!?\[[^\]]*\]\(([^)\s]+)(?:\s+"[^"]*")?\)')
FENCE = re.compile(r'^\s*(```|~~~)')
# Words of who ran what, and when, that a page standing alone has no use for.
NOTEBOOK = re.compile(r'\b(this|last|earlier|previous) session\b|\bengineer|\bmeasured here\b|'
                      r'\bthis machine\b|\bother jobs\b', re.I)


def outside_code(path: Path) -> list[str]:
    """The page's lines outside fenced code blocks."""
    out, fenced = [], False
    for line in path.read_text().splitlines():
        if FENCE.match(line):
            fenced = not fenced
        elif not fenced:
            out.append(line)
    return out


def anchors(path: Path) -> set[str]:
    """The anchors of a page's headings, as GitHub makes them (a repeated one gets -1, -2)."""
    seen: dict[str, int] = {}
    out = set()
    for line in outside_code(path):
        m = re.match(r'#{1,6}\s+(.*?)\s*#*$', line)
        if m:
            slug = re.sub(r'[^\w\- ]', '', m[1].lower()).replace(' ', '-')
            out.add(f'{slug}-{seen[slug]}' if slug in seen else slug)
            seen[slug] = seen.get(slug, 0) + 1
    return out


def links(path: Path) -> list[str]:
    """The relative link targets of a page (not http:, mailto: or its own #anchors)."""
    out = []
    for line in outside_code(path):
        for target in LINK.findall(re.sub(r'`[^`]*`', '', line)):
            if not re.match(r'[a-z][a-z0-9+.-]*:', target) and not target.startswith('#'):
                out.append(target)
    return out


def make_targets() -> dict[str, str]:
    """Each Makefile target and its prerequisites."""
    text = (ROOT / 'Makefile').read_text()
    return {m[1]: m[2] for m in re.finditer(r'^([a-z][\w-]*):(?!=)(.*)$', text, re.M)}


def test_the_readme_s_two_commands_are_targets_that_set_themselves_up():
    block = re.search(r'```bash\n(.*?)```', README.read_text(), re.S)[1]
    commands = [line.split('#')[0].split() for line in block.splitlines()]
    commands = [c for c in commands if c]
    assert [c for c in commands if c[0] == 'make'][:2] == [['make', 'run'], ['make', 'test']]
    targets = make_targets()
    for target in ('run', 'test'):
        assert 'setup' in targets[target].split(), f'make {target} does not set itself up'


def test_every_make_command_the_readme_names_is_a_target():
    named = set(re.findall(r'(?:`|^)make ([a-z][\w-]*)', README.read_text(), re.M))
    assert {'run', 'test'} <= named
    assert named <= set(make_targets()), named - set(make_targets())


def written_by_make() -> dict[Path, str]:
    """The pages a make target writes (``--doc PATH``), by path: the target that does."""
    text = (ROOT / 'Makefile').read_text()
    out = {}
    for target, recipe in re.findall(r'^([a-z][\w-]*):.*\n((?:\t.*\n?)*)', text, re.M):
        for page in re.findall(r'--doc (\S+)', recipe):
            out[(ROOT / page).resolve()] = target
    return out


@pytest.mark.parametrize('page', PAGES, ids=[p.name for p in PAGES])
def test_every_relative_link_resolves(page):
    pending = []
    for target in links(page):
        path, _, anchor = target.partition('#')
        file = (page.parent / path).resolve()
        if not file.exists() and file in written_by_make():
            pending.append(f'{path} (make {written_by_make()[file]})')
            continue
        assert file.exists(), f'{page.name}: {target} does not exist'
        if anchor and file.suffix == '.md':
            assert anchor in anchors(file), f'{page.name}: no heading #{anchor} in {path}'
    if pending:
        pytest.skip(f'{page.name} links pages not written yet: {", ".join(pending)}')


def test_the_readme_links_into_docs_and_shows_the_headline_figure():
    found = links(README)
    assert 'docs/fd.png' in found and 'docs/fd.md' in found
    assert sum(t.startswith('docs/') for t in found) >= 8


FIGURES = sorted(p for p in (ROOT / 'docs').rglob('*') if p.suffix in ('.png', '.gif'))
# A page that says where its figures come from: a study's stamp, or a date (YYYY-MM-DD).
STAMPED = re.compile(r'^(Made|Drawn) by `|\b20\d\d-\d\d-\d\d\b', re.M)


@pytest.mark.parametrize('figure', FIGURES, ids=[f.name for f in FIGURES])
def test_every_figure_is_shown_by_a_page_that_says_where_it_came_from(figure):
    shown = [page for page in PAGES
             if any((page.parent / t.partition('#')[0]).resolve() == figure
                    for t in links(page))]
    assert shown, f'{figure.relative_to(ROOT)} is shown by no page'
    assert any(STAMPED.search(page.read_text()) for page in shown), \
        f'{figure.relative_to(ROOT)}: no page showing it names the run that made it'


@pytest.mark.parametrize('page', PAGES, ids=[p.name for p in PAGES])
def test_no_page_reads_as_a_lab_notebook(page):
    hits = [line for line in page.read_text().splitlines() if NOTEBOOK.search(line)]
    assert not hits, hits
