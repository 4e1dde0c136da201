#!/usr/bin/env python3
"""Checks that the documentation works in a fresh clone.

    python3 tests/docs/check_links.py [--root DIR] [--git GIT] [FILE.md ...]

Without FILEs it checks README.md, docs/**/*.md and examples/*/README.md under the
root. For every relative link and image (Markdown inline and reference links, HTML
src/href) it requires a path that `git ls-files` lists: a file, or a folder holding
tracked files. Git-ignored output (build/, results/) is absent from a clone, so a link
into it is an error even when the file exists here. An anchor (#part) must name a
heading (GitHub's slugs) or an explicit id in the target Markdown file. External links
are not fetched. Prose (not code) must not describe "this machine": figures name the
machine type and date instead. Exit status 1 lists every problem; 77 (ctest skips)
when the root is not a git checkout.
"""
import argparse
import glob
import os
import re
import subprocess
import sys

SKIP = 77

FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,})")
CODE_SPAN = re.compile(r"(`+)(.+?)\1", re.S)
# [text](target) and ![alt](target); target may be <...> and be followed by a "title".
INLINE = re.compile(r"(!?)\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*(<[^>]*>|[^\s()]*(?:\([^\s()]*\)[^\s()]*)*)(?:\s+(?:\"[^\"]*\"|'[^']*'))?\s*\)")
REFERENCE = re.compile(r"^ {0,3}\[[^\]]+\]:\s*(<[^>]*>|\S+)", re.M)
HTML = re.compile(r"<(?:img|a|source)\b[^>]*?\b(?:src|href|srcset)\s*=\s*[\"']([^\"']+)[\"']", re.I)
HTML_ID = re.compile(r"<[a-z]+\b[^>]*?\b(?:id|name)\s*=\s*[\"']([^\"']+)[\"']", re.I)
HEADING = re.compile(r"^ {0,3}(#{1,6})\s+(.*?)\s*#*\s*$")
EXTERNAL = re.compile(r"^[a-z][a-z0-9+.-]*:", re.I)  # http:, https:, mailto:, ...
# "this machine", "this 2-core machine", "on this box", "our machine", "my laptop" ...
MACHINE = re.compile(r"\b(?:this|our|my)\s+(?:[\w.-]+\s+){0,2}(?:machine|computer|box|host|laptop|workstation|vm)\b", re.I)


def tracked_files(root, git):
    try:
        out = subprocess.run([git, "-C", root, "ls-files", "-z"], check=True, capture_output=True).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        print("check_links: %s is not a git checkout (%s); nothing to check against" % (root, e))
        sys.exit(SKIP)
    files = {p for p in out.decode("utf-8").split("\0") if p}
    folders = set()
    for p in files:
        parts = p.split("/")[:-1]
        for i in range(1, len(parts) + 1):
            folders.add("/".join(parts[:i]))
    return files, folders


def prose_lines(text):
    """(line number, line) for lines outside fenced code, with code spans blanked."""
    lines = text.split("\n")
    kept, fence = [], None
    for i, line in enumerate(lines, 1):
        m = FENCE.match(line)
        if fence:
            if m and m.group(1)[0] == fence[0] and len(m.group(1)) >= len(fence):
                fence = None
            kept.append((i, ""))
            continue
        if m:
            fence = m.group(1)
            kept.append((i, ""))
            continue
        kept.append((i, line))
    # Code spans may not cross paragraphs; blank them line by line after joining.
    joined = "\n".join(l for _, l in kept)
    joined = CODE_SPAN.sub(lambda m: re.sub(r"[^\n]", " ", m.group(0)), joined)
    return list(enumerate(joined.split("\n"), 1))


def slug(heading):
    """GitHub's anchor for a heading: formatting dropped, lower case, punctuation gone, spaces to '-'."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # links and images keep their text
    text = re.sub(r"<[^>]+>", "", text).replace("`", "")
    text = text.lower()
    text = "".join(c for c in text if c.isalnum() or c in "_- " or 0x300 <= ord(c) <= 0x36f)
    return text.replace(" ", "-")


def anchors(text):
    found, counts = set(), {}
    for _, line in prose_lines_keep_code_spans(text):
        m = HEADING.match(line)
        if m:
            base = slug(m.group(2))
            n = counts.get(base, 0)
            counts[base] = n + 1
            found.add(base if n == 0 else "%s-%d" % (base, n))
    found.update(HTML_ID.findall(text))
    return found


def prose_lines_keep_code_spans(text):
    # Headings may contain code spans, which GitHub keeps (without backticks) in the slug.
    lines, out, fence = text.split("\n"), [], None
    for i, line in enumerate(lines, 1):
        m = FENCE.match(line)
        if fence:
            if m and m.group(1)[0] == fence[0] and len(m.group(1)) >= len(fence):
                fence = None
            continue
        if m:
            fence = m.group(1)
            continue
        out.append((i, line))
    return out


def links(text):
    """(line, target, what) for every link and image outside code."""
    out = []
    for i, line in prose_lines(text):
        for m in INLINE.finditer(line):
            out.append((i, m.group(2).strip("<>"), "image" if m.group(1) else "link"))
        for m in HTML.finditer(line):
            out.append((i, m.group(1).split()[0], "html"))
        m = REFERENCE.match(line)
        if m:
            out.append((i, m.group(1).strip("<>"), "reference"))
    return out


def machine_wording(text):
    return [(i, m.group(0)) for i, line in prose_lines(text) for m in MACHINE.finditer(line)]


def check(root, files, tracked, folders):
    problems = []
    texts = {}

    def read(rel):
        if rel not in texts:
            with open(os.path.join(root, rel), encoding="utf-8") as f:
                texts[rel] = f.read()
        return texts[rel]

    for rel in files:
        text = read(rel)
        here = os.path.dirname(rel)
        for line, target, what in links(text):
            where = "%s:%d: %s %r" % (rel, line, what, target)
            if not target or EXTERNAL.match(target) or target.startswith("//"):
                continue
            path, _, anchor = target.partition("#")
            path = path.split("?")[0]
            if path:
                joined = path.lstrip("/") if path.startswith("/") else os.path.join(here, path)
                resolved = os.path.normpath(joined).replace(os.sep, "/")
                if resolved == ".":
                    resolved = ""
                if resolved.startswith("../") or resolved == "..":
                    problems.append(where + ": points outside the repository")
                    continue
                if resolved in tracked:
                    pass
                elif resolved == "" or resolved.rstrip("/") in folders:
                    if anchor:
                        problems.append(where + ": an anchor on a folder")
                    continue
                elif os.path.exists(os.path.join(root, resolved)):
                    problems.append(where + ": %s exists here but is not tracked by git "
                                    "(ignored or not added), so a fresh clone lacks it" % resolved)
                    continue
                else:
                    problems.append(where + ": %s does not exist" % resolved)
                    continue
            else:
                resolved = rel
            if anchor and resolved.endswith(".md"):
                if anchor.lower() not in {a.lower() for a in anchors(read(resolved))}:
                    problems.append(where + ": no heading or id %r in %s" % (anchor, resolved))
        for line, phrase in machine_wording(text):
            problems.append("%s:%d: machine-specific wording %r: name the machine type and the date "
                            "(e.g. 'a 2-core Debian 12 x86-64 VM, 2026-12-12')" % (rel, line, phrase))
    return problems


def default_files(root):
    found = ["README.md"] if os.path.exists(os.path.join(root, "README.md")) else []
    found += sorted(glob.glob("docs/**/*.md", root_dir=root, recursive=True))
    found += sorted(glob.glob("examples/*/README.md", root_dir=root))
    return [f.replace(os.sep, "/") for f in found]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--root", default=os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    p.add_argument("--git", default="git")
    p.add_argument("files", nargs="*", help="Markdown files, relative to the root")
    a = p.parse_args(argv)
    root = os.path.abspath(a.root)
    tracked, folders = tracked_files(root, a.git)
    files = [os.path.relpath(f if os.path.isabs(f) else os.path.join(root, f), root).replace(os.sep, "/")
             for f in a.files] or default_files(root)
    problems = check(root, files, tracked, folders)
    for problem in problems:
        print(problem)
    if problems:
        print("check_links: %d problem(s) in %d file(s)" % (len(problems), len(files)))
        return 1
    print("check_links: every link in %d file(s) resolves to a tracked file: %s" % (len(files), ", ".join(files)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
