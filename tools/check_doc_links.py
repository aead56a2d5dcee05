#!/usr/bin/env python3
"""Checks the links of the project's Markdown: every relative link names a file or folder of the
repository, and every #anchor a heading of its target (GitHub's anchors: the heading in lower
case, punctuation dropped, spaces as hyphens, -1, -2 ... for repeats). Links to the web and
mailto: are not followed. Also fails on a link to a path outside the repository.

  tools/check_doc_links.py [ROOT]     exit 1 and one line per broken link (file:line: link: why)

Run by the suite (test doc_links).
"""
import pathlib
import re
import sys

LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)|!\[[^\]]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^\s*(```|~~~)")


def slug(heading):
    text = re.sub(r"<[^>]+>", "", heading.strip()).lower()
    text = re.sub(r"[^\w\- ]", "", text)  # letters, digits, _, - and spaces stay
    return text.replace(" ", "-")


def anchors(path, cache={}):
    if path not in cache:
        found, seen, fenced = set(), {}, False
        for line in path.read_text(encoding="utf-8").splitlines():
            if FENCE.match(line):
                fenced = not fenced
                continue
            m = None if fenced else re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
            if m:
                s = slug(m.group(1))
                n = seen.get(s, 0)
                found.add(s if n == 0 else "%s-%d" % (s, n))
                seen[s] = n + 1
        found |= set(re.findall(r'<a\s+(?:name|id)="([^"]+)"', path.read_text(encoding="utf-8")))
        cache[path] = found
    return cache[path]


def check(root):
    bad = []
    files = sorted(p for p in root.rglob("*.md")
                   if not any(part in ("node_modules", "build", ".git") or part.startswith("build")
                              for part in p.relative_to(root).parts))
    for f in files:
        fenced = False
        for n, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1):
            if FENCE.match(line):
                fenced = not fenced
                continue
            if fenced:
                continue
            line = re.sub(r"`[^`]*`", "", line)  # code spans are not links
            for m in LINK.finditer(line):
                link = m.group(1) or m.group(2)
                if re.match(r"^[a-z][a-z0-9+.-]*:", link):  # http:, https:, mailto: ...
                    continue
                target, _, anchor = link.partition("#")
                where = "%s:%d: %s" % (f.relative_to(root), n, link)
                dest = (f.parent / target).resolve() if target else f
                try:
                    dest.relative_to(root)
                except ValueError:
                    bad.append("%s: outside the repository" % where)
                    continue
                if not dest.exists():
                    bad.append("%s: no such file" % where)
                    continue
                if anchor and dest.suffix == ".md" and anchor not in anchors(dest):
                    bad.append("%s: no heading with that anchor in %s" % (where, dest.relative_to(root)))
    return files, bad


def main(argv):
    root = pathlib.Path(argv[1] if len(argv) > 1 else pathlib.Path(__file__).resolve().parents[1]).resolve()
    files, bad = check(root)
    for b in bad:
        print(b)
    print("check_doc_links: %d Markdown files, %d broken link(s)" % (len(files), len(bad)),
          file=sys.stderr if bad else sys.stdout)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
