#!/usr/bin/env python3
"""Fails on any citation of a document or path that the repository does not contain.

Scans every file git knows in the repository (tracked, and new files not ignored), text files only,
and reports, as FILE:LINE: reason,
  - a path into a `shared` folder (`../shared`, `/work/shared/...`, `shared/...`): it lies outside;
  - a relative path climbing out of the repository (`../x` from the root);
  - a document cited by its bare name (`FORMAT §5`, `DESIGN "..."`, any `WORD §n`) instead of a path;
  - a `*.md` path that does not exist (relative to the root; a Markdown link relative to its file);
  - a path under one of the repository's top-level folders (`docs/`, `scripts/`, `core/`, ...) that
    matches no file or folder (`<name>`, `{x}` and `*` stand for any text);
  - a section cited after a document (`docs/FORMAT.md §7`, `docs/RESULTS.md, "Tuning λ"`) that the
    document has no heading for.
URLs and absolute system paths (/usr/bin/chromium) are not citations.

Usage: scripts/check-references.py [--root DIR]   exit 0 when nothing is found, 1 otherwise
       (the last line counts the check as one verdict: "check-references: 1 passed, 0 failed")
       scripts/check-references.py --self-test    checks that the checker finds references injected
                                                   into a copy of the repository, in every file type
"""
import argparse
import fnmatch
import os
import re
import shutil
import subprocess
import sys
import tempfile

URL = re.compile(r"\b[a-z][a-z0-9+.-]*://[^\s)\"'`>]+")
# Variables that stand for the repository root in scripts and CMake files.
ROOT_PREFIX = re.compile(r'(\$\{CMAKE_SOURCE_DIR\}|\$\{PROJECT_SOURCE_DIR\}|"\$root"|\$root|\$\{root\})/')
SHARED = re.compile(r"(?<![\w.-])shared/|(?:\.\./)+shared\b")
BARE_DOC = re.compile(r"\b(FORMAT|DESIGN|ARCHITECTURE)\b(?!\.md)|\b([A-Z][A-Z_]{2,}) §")
MD_PATH = re.compile(r"(?<![\w./$}-])((?:\.\.?/)*[\w.-]+(?:/[\w.-]+)*\.md)\b")
# Lines that name paths the compiler or a tool resolves, not a reader: includes (relative to an
# include directory), Dockerfile parser directives (`# syntax=docker/dockerfile:1`).
NOT_CITATION = re.compile(r"\s*#\s*include\b|# syntax=")
MD_LINK = re.compile(r"\]\(([^)\s#]*)(?:#([^)\s]*))?\)")
SECTION_AFTER = re.compile(r"\A[),`]*\s*((?:§\s*\d+(?:\.\d+)*(?:\s*(?:–|-|,|and|or)\s*)?)+|\"[^\"]+\")")
PATH_CHARS = r"[\w.<>*{}+-]"


def tracked_files(root):
    out = subprocess.run(["git", "-C", root, "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                         check=True, capture_output=True).stdout
    return sorted({f for f in out.decode().split("\0") if f and os.path.isfile(os.path.join(root, f))})


def read_text(path):
    with open(path, "rb") as f:
        data = f.read()
    if b"\0" in data:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


class Tree:
    def __init__(self, root, files):
        self.root = root
        self.files = set(files)
        self.dirs = {os.path.dirname(f) for f in files}
        for d in list(self.dirs):
            while d:
                d = os.path.dirname(d)
                self.dirs.add(d)
        self.top = sorted({f.split("/", 1)[0] for f in files if "/" in f})
        self._headings = {}

    def exists(self, rel):
        rel = rel.rstrip("/")
        if rel in self.files or rel in self.dirs:
            return True
        if re.search(r"[<>*{}]", rel):
            pattern = re.sub(r"<[^>]*>|\{[^}]*\}", "*", rel)
            return any(fnmatch.fnmatchcase(p, pattern) for p in self.files | self.dirs)
        return False

    def headings(self, rel):
        if rel not in self._headings:
            text = read_text(os.path.join(self.root, rel)) or ""
            # Headings, and paragraphs or list items that start with a bold title (**Fit size.**).
            self._headings[rel] = [m.group(1) or m.group(2) for m in re.finditer(
                r"^#+\s+(.+?)\s*$|^(?:\s*(?:[-*]|\d+\.)\s+)?\*\*(.+?)\*\*", text, re.M)]
        return self._headings[rel]

    def anchors(self, rel):
        """The #anchors of a Markdown file's headings, as GitHub makes them."""
        return {re.sub(r"[^\w\- ]", "", h.lower()).replace(" ", "-") for h in self.headings(rel)}


def normalize(base_dir, rel):
    """rel resolved against base_dir, as a path inside the repository, or None if it leaves it."""
    path = os.path.normpath(os.path.join(base_dir, rel))
    return None if path == ".." or path.startswith("../") else ("" if path == "." else path)


def check_section(tree, doc, rest):
    """Problems with a section cited right after `doc` (rest: the text following the citation)."""
    m = SECTION_AFTER.match(rest)
    if not m or not doc.endswith(".md"):
        return []
    heads = tree.headings(doc)
    cited = m.group(1)
    if cited.startswith('"'):
        title = cited.strip('"')
        if any(title.lower() in h.lower() for h in heads):
            return []
        return [f'{doc} has no heading "{title}"']
    problems = []
    for n in re.findall(r"§\s*(\d+)", cited):
        if not any(re.match(rf"{n}(\.|\s|$)", h) for h in heads):
            problems.append(f"{doc} has no section {n}")
    return problems


def check_line(tree, path, line):
    problems = []
    if NOT_CITATION.match(line):
        return problems
    line = URL.sub(" ", line).replace("\\.", ".")  # a regular expression's \. is a dot
    line = ROOT_PREFIX.sub(" ", line)
    base = os.path.dirname(path)
    outside = [m.span() for m in SHARED.finditer(line)]
    for m in SHARED.finditer(line):
        problems.append(f"'{m.group(0)}' is outside the repository")
    for m in BARE_DOC.finditer(line):
        word = m.group(1) or m.group(2)
        problems.append(f"'{word}' cites a document by name; cite its path in the repository")
    # Markdown links resolve relative to their file (and may name a heading after #).
    links = [m for m in MD_LINK.finditer(line)] if path.endswith(".md") else []
    for m in links:
        rel, anchor = m.group(1), m.group(2)
        if rel.startswith("/"):
            continue  # not a repository link
        target = normalize(base, rel) if rel else path
        if target is None or not tree.exists(target):
            problems.append(f"link '{rel}' does not exist")
        elif anchor and target.endswith(".md") and anchor not in tree.anchors(target):
            problems.append(f"link '{rel}#{anchor}': {target} has no such heading")
    outside += [m.span(1) for m in links]
    for m in MD_PATH.finditer(line):
        rel = m.group(1)
        if any(a < m.end() and m.start() < b for a, b in outside):
            continue  # reported above, or a link
        target = normalize("" if not rel.startswith("../") and not rel.startswith("./") else base, rel)
        if target is None:
            problems.append(f"'{rel}' leads out of the repository")
        elif not tree.exists(target):
            problems.append(f"'{rel}' does not exist")
        else:
            problems += check_section(tree, target, line[m.end():])
    top = "|".join(re.escape(t) for t in tree.top)
    for m in re.finditer(rf"(?<![\w./$}}-])(?:\./)?((?:{top})/{PATH_CHARS}*(?:/{PATH_CHARS}*)*)", line):
        rel = m.group(1).rstrip(".")
        if any(a < m.end(1) and m.start(1) < b for a, b in outside):
            continue  # a link, checked above
        if rel.endswith(">") and "<" not in rel:
            rel = rel.rstrip(">")  # the end of a CMake generator expression
        if rel.endswith(".md") or tree.exists(rel):
            continue  # .md: checked above
        if rel.count("/") == 1 and rel.split("/")[1] in tree.top:
            continue  # `server/client`: prose
        problems.append(f"'{rel}' does not exist")
    return problems


def check(root, skip=()):
    files = tracked_files(root)
    tree = Tree(root, files)
    findings = []
    scanned = 0
    for f in files:
        if f in skip:
            continue
        text = read_text(os.path.join(root, f))
        if text is None:
            continue
        scanned += 1
        for n, line in enumerate(text.splitlines(), 1):
            for p in check_line(tree, f, line):
                findings.append((f, n, p))
    return scanned, findings


# The checker itself spells every form it looks for.
SELF = "scripts/check-references.py"

# (file, text appended to it, what the checker must report). One of each kind of file.
INJECTIONS = [
    ("core/src/mesh/mesh.cpp", "// see ../shared/FORMAT.md §2\n", "outside the repository"),
    ("CMakeLists.txt", "# as DESIGN.md says\n", "'DESIGN.md' does not exist"),
    ("proto/sigparam/v1/sigparam.proto", "// status codes: DESIGN \"Service\"\n", "'DESIGN' cites a document"),
    ("scripts/build.sh", "# FORMAT §5\n", "'FORMAT' cites a document"),
    ("docs/DEPLOY.md", "See docs/NO-SUCH.md.\n", "'docs/NO-SUCH.md' does not exist"),
    ("deploy/service.yaml", "# run scripts/no-such-script.sh first\n", "'scripts/no-such-script.sh' does not exist"),
    ("docker/Dockerfile", "# see /work/shared/paper/x.md\n", "outside the repository"),
    ("README.md", "[format](docs/FORMAT.md) and docs/FORMAT.md §99\n", "has no section 99"),
    ("server/README.md", "[guide](../docs/NO-SUCH.md)\n", "does not exist"),
    ("docs/BENCHMARKS.md", "[format](FORMAT.md#no-such-heading)\n", "has no such heading"),
    ("docs/RESULTS.md", "as docs/RESULTS.md, \"No such section\" says\n", 'has no heading "No such section"'),
]
# Text that is not a citation of a missing document, appended to README.md and docs/DEPLOY.md.
CLEAN = ("Chromium is /usr/bin/chromium; see https://example.org/docs/NO-SUCH.md and "
         "http://x/shared/FORMAT.md; the server/client split; std::shared_ptr; docs/FORMAT.md §7, "
         "§3–§4; docs/RESULTS.md, \"Tuning λ\"; [results](docs/RESULTS.md); scripts/; tests/core/<area>/.\n")
CLEAN_IN_DOCS = "[format](FORMAT.md#7-outputs-of-a-bake), [top](#deploying-sigparam-server), [code](../core/).\n"


def self_test():
    root = subprocess.run(["git", "rev-parse", "--show-toplevel"], cwd=os.path.dirname(os.path.abspath(__file__)),
                          check=True, capture_output=True, text=True).stdout.strip()
    passed = failed = 0

    def verdict(ok, what):
        nonlocal passed, failed
        print(f"  {'ok  ' if ok else 'FAIL'} {what}")
        passed += ok
        failed += not ok

    with tempfile.TemporaryDirectory() as tmp:
        copy = os.path.join(tmp, "repo")
        for f in tracked_files(root):
            os.makedirs(os.path.join(copy, os.path.dirname(f)), exist_ok=True)
            shutil.copy2(os.path.join(root, f), os.path.join(copy, f))
        subprocess.run(["git", "init", "-q", copy], check=True)
        _, before = check(copy, skip={SELF})
        with open(os.path.join(copy, "README.md"), "a") as f:
            f.write(CLEAN)
        with open(os.path.join(copy, "docs", "DEPLOY.md"), "a") as f:
            f.write(CLEAN_IN_DOCS)
        _, clean = check(copy, skip={SELF})
        verdict(clean == before, "URLs, system paths and prose add no finding")
        for f, n, p in clean[len(before):] if clean != before else ():
            print(f"       {f}:{n}: {p}")
        lines = {}
        for path, text, _ in INJECTIONS:
            with open(os.path.join(copy, path), "a") as f:
                f.write(text)
            with open(os.path.join(copy, path)) as f:
                lines[path] = sum(1 for _ in f)
        _, after = check(copy, skip={SELF})
        for path, text, expected in INJECTIONS:
            hit = [p for (f, n, p) in after if f == path and n == lines[path] and expected in p]
            verdict(bool(hit), f"{path}: {text.strip()!r} -> {expected!r}")
        rc = subprocess.run([sys.executable, os.path.join(root, SELF), "--root", copy],
                            capture_output=True).returncode
        verdict(rc == 1, "the checker exits 1 on the copy with the injected references")
    print(f"check-references self-test: {passed} passed, {failed} failed")
    return 0 if failed == 0 and passed > 0 else 1


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default=None)
    ap.add_argument("--self-test", action="store_true")
    args = ap.parse_args()
    if args.self_test:
        return self_test()
    root = args.root or subprocess.run(["git", "rev-parse", "--show-toplevel"], check=True,
                                       capture_output=True, text=True).stdout.strip()
    scanned, findings = check(root, skip={SELF})
    for f, n, p in findings:
        print(f"{f}:{n}: {p}")
    bad = len({f for f, _, _ in findings})
    print(f"check-references: {len(findings)} references to documents the repository does not contain, "
          f"in {bad} of {scanned} files")
    ok = scanned > 0 and not findings
    print(f"check-references: {int(ok)} passed, {int(not ok)} failed")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
