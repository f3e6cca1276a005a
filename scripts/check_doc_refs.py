#!/usr/bin/env python3
"""Check that every `docs/<topic>.md §N` reference in the repository names a section that exists.

Sections are the numbered headings of docs/*.md ("## 7. ..." is §7, "### 10.2 ..." is §10.2).
References are read from the tracked files (and, inside docs/, the bare `<topic>.md §N` form);
ranges (§8-9) and lists (§5.1, §8) are expanded. Also fails on any citation of the team's
notes outside the repository (the sibling shared folder). Run from the repository root:
python3 scripts/check_doc_refs.py
"""

import re
import subprocess
import sys
from pathlib import Path

TOPICS = "README|track-models|vehicle-models|settlement|irregularities|numerics|calibration"
HEADING = re.compile(r"^#{2,4}\s+(\d+(?:\.\d+)*)\.?\s")
# A file name, an optional closing backtick, then optional sections: "§7", "§8-9", "§5.1, §8".
REF = re.compile(
    r"(?P<prefix>docs/)?(?P<name>(?:%s)\.md)`?(?P<secs>(?:,?\s?§\d+(?:\.\d+)?(?:-\d+(?:\.\d+)?)?)*)"
    % TOPICS
)
ANY_DOC = re.compile(r"docs/([\w.-]+\.md)")
OUTSIDE = ("shared" + "/reference", ".." + "/shared")
SEC = re.compile(r"§(\d+(?:\.\d+)?)(?:-(\d+(?:\.\d+)?))?")


def sections(path):
    found = set()
    for line in path.read_text(encoding="utf-8").splitlines():
        match = HEADING.match(line)
        if match:
            found.add(match.group(1))
    return found


def expand(start, end):
    if end is None:
        return [start]
    if "." in start or "." in end:
        return [start, end]
    return [str(n) for n in range(int(start), int(end) + 1)]


def main():
    docs = {p.name: sections(p) for p in Path("docs").glob("*.md")}
    files = subprocess.check_output(["git", "ls-files"], text=True).split()
    errors, checked = [], 0
    for name in files:
        path = Path(name)
        if path.suffix not in {".rs", ".md", ".toml", ".sh", ".py"} or not path.is_file():
            continue
        in_docs = path.parts[0] == "docs"
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if any(outside in line for outside in OUTSIDE):
                errors.append(f"{name}:{number}: cites notes outside the repository: {line.strip()}")
            for doc in ANY_DOC.finditer(line):
                if doc.group(1) not in docs:
                    errors.append(f"{name}:{number}: docs/{doc.group(1)} does not exist")
            for ref in REF.finditer(line):
                target = ref.group("name")
                if not ref.group("prefix") and not in_docs:
                    if ref.group("secs"):
                        errors.append(f"{name}:{number}: bare {target} (write docs/{target})")
                    continue
                if target not in docs:
                    errors.append(f"{name}:{number}: docs/{target} does not exist")
                    continue
                for sec in SEC.finditer(ref.group("secs")):
                    for wanted in expand(sec.group(1), sec.group(2)):
                        checked += 1
                        if wanted not in docs[target]:
                            errors.append(f"{name}:{number}: docs/{target} has no §{wanted}")
    for error in errors:
        print(error)
    print(f"{checked} section references checked, {len(errors)} problems")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
