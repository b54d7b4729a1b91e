"""Project-wide conventions, checked over the whole tree."""

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "forcetopo"


def _sources():
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def test_numba_flags_only_in_numba_module():
    """fastmath/parallel/cache are decided in forcetopo/_numba.py only (bit-exact resume)."""
    pattern = re.compile(r"\b(njit|numba\.jit|@jit)\s*\(|fastmath\s*=|parallel\s*=\s*True")
    offenders = []
    for path in _sources():
        if path.name == "_numba.py":
            continue
        for lineno, line in enumerate(path.read_text().splitlines(), 1):
            if pattern.search(line.split("#", 1)[0]):
                offenders.append(f"{path.relative_to(PACKAGE)}:{lineno}: {line.strip()}")
    assert offenders == []


def test_gpl_and_test_only_libraries_not_imported_by_package():
    """cripser is GPL (benchmarks only). Of GUDHI the package uses only hera (BSD), in
    homology/distances.py; gudhi.bottleneck (CGAL, GPL) and the rest (test references) never."""
    cripser = re.compile(r"^\s*(import|from)\s+cripser\b", re.MULTILINE)
    gudhi = re.compile(r"^\s*(import|from)\s+gudhi\b.*$", re.MULTILINE)
    offenders = [str(p.relative_to(PACKAGE)) for p in _sources() if cripser.search(p.read_text())]
    for path in _sources():
        for line in gudhi.finditer(path.read_text()):
            text = line.group(0).strip()
            if (path.relative_to(PACKAGE).as_posix() != "homology/distances.py"
                    or text != "from gudhi import hera"):
                offenders.append(f"{path.relative_to(PACKAGE)}: {text}")
    bottleneck = re.compile(r"gudhi\.bottleneck_distance\s*\(|^\s*from gudhi import .*bottleneck"
                            r"|^\s*import gudhi\.bottleneck", re.MULTILINE)
    offenders += [str(p.relative_to(PACKAGE)) for p in _sources()
                  if bottleneck.search(p.read_text())]
    assert offenders == []


def test_no_pickle_loading():
    pattern = re.compile(r"allow_pickle\s*=\s*True|pickle\.load|\bdill\b")
    offenders = [str(p.relative_to(PACKAGE)) for p in _sources() if pattern.search(p.read_text())]
    assert offenders == []


def _lines_matching(pattern, *, skip=()):
    """``file:line: text`` of every package line matching ``pattern`` (files named in
    ``skip`` excepted)."""
    found = []
    for path in _sources():
        if path.name in skip:
            continue
        for lineno, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if pattern.search(line):
                found.append(f"{path.relative_to(PACKAGE)}:{lineno}: {line.strip()}")
    return found


def test_every_writer_goes_through_the_atomic_module():
    """Files are written by forcetopo/_atomic.py (temporary file, fsync, rename, directory
    fsync); no private copy of it elsewhere."""
    pattern = re.compile(r"os\.fsync\(|tempfile\.mkstemp\(|\.tmp-\{os\.getpid\(\)\}|"
                         r"os\.replace\(")
    assert _lines_matching(pattern, skip={"_atomic.py"}) == []


def test_every_reader_checks_the_format_version_in_one_place():
    """forcetopo/io/format_check.py alone compares a file's ``format_version``."""
    pattern = re.compile(r"format_version.*(split\(|\.get\(|==|!=)")
    found = [line for line in _lines_matching(pattern, skip={"format_check.py"})
             if "check_format(" not in line]
    assert found == []


# ----------------------------------------------------------------------------- words and paths

#: Words about how the code was made, and paths outside the repository. The project speaks of
#: itself alone: its docs cite ``docs/model.md``, never a file that is not in the repository.
#: The one path outside it that may be named is ``../shared/data/photoelastic``, where the
#: optional real photos of the skip-when-absent tests and benchmarks live (tests/conftest.py).
FORBIDDEN = {
    "process word": re.compile(
        r"\b(sessions?|agents?|reviewers?|integrators?(?= (?:merge|will|should))|"
        r"contract notes?|tickets?|sprints?)\b"
        r"|\bhelpers?\b(?!\s+(?:functions?|modules?|class(?:es)?|scripts?)\b)"
        r"|\b(?:the|a|our|team) leads?\b|\blead (?:developers?|engineers?)\b"
        r"|\b(?:issues?|PR|pull requests?|tasks?) ?#?\d+\b|(?<![\w&/#])#\d{1,4}\b"
        r"|\bthe issue(?:'s| (?:quotes|asks|says|wants))\b|\bthe review\b|\bthe team(?:'s)?\b"
        r"|\bthis work\b|\bthis project's machine\b|\bthis (?:2|two)-core machine\b",
        re.IGNORECASE),
    "path outside the repository": re.compile(
        r"(?<![\w.])/(?:tmp|work)/|shared/spec\b|\.\./shared/(?!data/photoelastic\b)"),
}

#: (file, phrase) pairs where a flagged word means something else.
ALLOWED = {
    ("*", 'scope="session"'),            # pytest fixture scope
    ("*", "test session"),
    ("*", "session fixture"),
    ("forcetopo/_progress.py", "this session"),  # a progress bar's run in this process
}

SCANNED = ("forcetopo", "docs", "benchmarks", "tests")
SUFFIXES = {".py", ".md", ".toml", ".txt", ".cfg", ".sh", ".rst"}


def _text_files():
    for top in SCANNED:
        for path in sorted((ROOT / top).rglob("*")):
            if (path.suffix in SUFFIXES and path.is_file() and "__pycache__" not in path.parts
                    and path != Path(__file__).resolve()):
                yield path
    for name in ("README.md", "CHANGELOG.md", "pyproject.toml"):
        if (ROOT / name).exists():
            yield ROOT / name


def _allowed(rel, line, match):
    for where, phrase in ALLOWED:
        if where in ("*", rel) and phrase in line and match.group(0).lower() in phrase.lower():
            return True
    return False


def test_no_process_words_or_paths_outside_the_repository():
    offenders = []
    for path in _text_files():
        rel = path.relative_to(ROOT).as_posix()
        for lineno, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            for what, pattern in FORBIDDEN.items():
                for match in pattern.finditer(line):
                    if not _allowed(rel, line, match):
                        offenders.append(f"{rel}:{lineno}: {what} {match.group(0)!r}: "
                                         f"{line.strip()[:100]}")
    assert offenders == [], "\n".join(offenders)


def test_the_word_patterns_catch_what_they_should():
    words = FORBIDDEN["process word"]
    paths = FORBIDDEN["path outside the repository"]
    for text in ("in session 2", "the other helpers' runs", "as the reviewer asked",
                 "issue 3", "see #12", "Contract note (engine)", "our lead said",
                 "the issue's bar", "the review fuzzed", "the team's tests", "before this work",
                 "this project's machine", "machine (this 2-core machine)"):
        assert words.search(text), text
    for text in ("static friction leads to more clusters", "a helper function", "#1f77b4",
                 "Gear integrator", "issues",
                 "C0 and C1", "leading order", "this works", "the reviewed list"):
        assert not words.search(text), text
    for text in ("see /tmp/ft/x.md", "/work/main", "shared/spec/model.md", "../shared/paper"):
        assert paths.search(text), text
    for text in ("../shared/data/photoelastic", "docs/model.md", "a/tmp/b", "$TMPDIR/x"):
        assert not paths.search(text), text


# ----------------------------------------------------------------------------- import cycles


def _module_name(path):
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_type_checking(node):
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _runtime_imports(tree):
    """Import nodes anywhere in the module (functions and classes included), except those
    under ``if TYPE_CHECKING:``, which never run."""
    stack = [tree]
    while stack:
        node = stack.pop()
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                stack.extend(child.orelse)
                continue
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                yield child
            stack.append(child)


def import_graph():
    """Module -> the forcetopo modules it imports (edges to the module named, or to the
    submodule for ``from package import submodule``; importing ``a.b.c`` also runs ``a`` and
    ``a.b``, but those implicit parent edges are not counted: every package's ``__init__``
    would otherwise form a cycle with the submodules it re-exports)."""
    files = {_module_name(p): p for p in _sources()}
    packages = {_module_name(p) for p in _sources() if p.name == "__init__.py"}
    graph = {}
    for name, path in files.items():
        base = name if name in packages else name.rpartition(".")[0]
        edges = set()
        for node in _runtime_imports(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                edges.update(a.name for a in node.names if a.name in files)
                continue
            if node.level:
                anchor = base.split(".")
                anchor = anchor[:len(anchor) - (node.level - 1)]
                target = ".".join(anchor + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target not in files:
                continue
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                edges.add(sub if sub in files else target)
        edges.discard(name)
        graph[name] = edges
    return graph


def _strongly_connected(graph):
    """Tarjan's algorithm, iteratively; the components with more than one module."""
    index, low, on_stack, stack, out = {}, {}, set(), [], []
    counter = [0]
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter[0]
                    counter[0] += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        out.append(sorted(component))
    return out


def test_no_import_cycles_between_modules():
    graph = import_graph()
    assert len(graph) > 50 and "forcetopo.simulate.engine" in graph["forcetopo.simulate.run"]
    cycles = _strongly_connected(graph)
    assert cycles == [], "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


def test_the_cycle_finder_finds_cycles():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": set(), "e": {"e2"}, "e2": {"e"}}
    assert sorted(_strongly_connected(graph)) == [["a", "b", "c"], ["e", "e2"]]
    assert _strongly_connected({"a": {"b"}, "b": set()}) == []
