"""The inputs of requirements.lock and their hash (standard library only: setup.sh runs it before any venv).

The inputs are every requirement line of ``requirements*.txt`` (comments and blank lines dropped) and
setup.py's ``install_requires`` and ``extras_require`` (read with ``ast``, setup.py is not run). Their hash
is the SHA-256 of the sorted lines ``SOURCE: REQUIREMENT`` (whitespace removed), so editing a comment,
reordering lines or changing setup.py's entry points leaves it unchanged, and adding, removing or
re-pinning a requirement changes it. scripts/lock.sh writes it into the lock's header
(``# inputs-sha256: HEX``); test/test_lock.py and scripts/setup.sh recompute it to tell a stale lock.

Usage: ``python3 scripts/lock_inputs.py [ROOT]`` prints the hash;
``python3 scripts/lock_inputs.py --check [ROOT]`` exits 1 (with a message) when requirements.lock is stale.
"""
from __future__ import annotations

import ast
import hashlib
import re
import sys
from pathlib import Path

LOCK_NAME = "requirements.lock"
_SPACE = re.compile(r"\s+")
HASH_LINE = re.compile(r"^# inputs-sha256: ([0-9a-f]{64})$", re.MULTILINE)


def requirement_files(root: Path) -> list[Path]:
    """Every ``requirements*.txt`` at the project root, sorted by name."""
    return sorted(root.glob("requirements*.txt"))


def _file_requirements(path: Path) -> list[str]:
    """The requirement lines of one requirements file, comments and blank lines dropped."""
    lines = []
    for raw in path.read_text(encoding="utf-8").splitlines():
        line = raw.split(" #", 1)[0].strip() if not raw.lstrip().startswith("#") else ""
        if line:
            lines.append(line)
    return lines


def setup_requirements(root: Path) -> dict[str, list[str]]:
    """setup.py's ``install_requires`` and each ``extras_require[EXTRA]``, keyed by that name."""
    tree = ast.parse((root / "setup.py").read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "setup":
            keywords = {k.arg: k.value for k in node.keywords if k.arg}
            out: dict[str, list[str]] = {}
            if "install_requires" in keywords:
                out["install_requires"] = list(ast.literal_eval(keywords["install_requires"]))
            if "extras_require" in keywords:
                for extra, reqs in ast.literal_eval(keywords["extras_require"]).items():
                    out[f"extras_require[{extra}]"] = list(reqs)
            return out
    raise ValueError("setup.py has no setup(...) call")


def requirements(root: Path) -> list[tuple[str, str]]:
    """Every input requirement as (source, requirement string), sources like ``requirements.txt``."""
    found = [(p.name, line) for p in requirement_files(root) for line in _file_requirements(p)]
    for key, reqs in setup_requirements(root).items():
        found += [(f"setup.py:{key}", req) for req in reqs]
    return found


def inputs_hash(root: Path) -> str:
    """SHA-256 (hex) of the sorted ``SOURCE: REQUIREMENT`` lines, whitespace removed."""
    lines = sorted(f"{src}: {_SPACE.sub('', req)}" for src, req in requirements(root))
    return hashlib.sha256("\n".join(lines).encode("utf-8")).hexdigest()


def recorded_hash(lock_text: str) -> str | None:
    """The inputs hash a lock file's header records, or None."""
    match = HASH_LINE.search(lock_text)
    return match.group(1) if match else None


def main(argv: list[str]) -> int:
    """Print the inputs hash, or with --check tell whether requirements.lock is stale."""
    check = "--check" in argv
    args = [a for a in argv if a != "--check"]
    root = Path(args[0]) if args else Path(__file__).resolve().parent.parent
    current = inputs_hash(root)
    if not check:
        print(current)
        return 0
    lock = root / LOCK_NAME
    recorded = recorded_hash(lock.read_text(encoding="utf-8")) if lock.exists() else None
    if recorded != current:
        print(f"{LOCK_NAME} is stale against requirements*.txt / setup.py (records {recorded}, inputs are "
              f"{current}): run `bash scripts/lock.sh`", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
