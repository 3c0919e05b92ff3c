"""requirements.lock is current: it locks every requirement of requirements*.txt and setup.py, at the pinned
versions, with hashes, and its header records the hash of those inputs (no network: files only).

When a test here fails after a requirement changed: run ``bash scripts/lock.sh`` and commit the lock, then
``bash scripts/setup.sh`` (it installs from the lock).
"""
from __future__ import annotations

import importlib.metadata
import importlib.util
import re
import shutil
import sys
from pathlib import Path

import pytest
from packaging.markers import Marker
from packaging.requirements import Requirement
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]
LOCK = ROOT / "requirements.lock"
FIX = "run `bash scripts/lock.sh` and commit requirements.lock"
#: one entry of the lock: ``name==version`` then its ``--hash=sha256:...`` options (continued lines)
ENTRY = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==(\S+)((?:\s*\\\n\s+--hash=sha256:[0-9a-f]{64})*)", re.MULTILINE)


def _load_lock_inputs():
    spec = importlib.util.spec_from_file_location("lock_inputs", ROOT / "scripts" / "lock_inputs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


lock_inputs = _load_lock_inputs()


def canonical(name: str) -> str:
    """PEP 503 normalised distribution name."""
    return re.sub(r"[-_.]+", "-", name).lower()


def locked() -> dict[str, str]:
    """{normalised name: version} of every entry in requirements.lock."""
    assert LOCK.exists(), f"requirements.lock is missing: {FIX}"
    return {canonical(m.group(1)): m.group(2) for m in ENTRY.finditer(LOCK.read_text(encoding="utf-8"))}


def test_the_header_records_the_hash_of_the_current_inputs():
    recorded = lock_inputs.recorded_hash(LOCK.read_text(encoding="utf-8"))
    assert recorded, f"requirements.lock has no '# inputs-sha256:' line: {FIX}"
    assert recorded == lock_inputs.inputs_hash(ROOT), f"requirements.lock is stale against requirements*.txt / " \
                                                      f"setup.py: {FIX}"


def test_the_inputs_cover_every_requirement_file_and_the_setup_extras():
    sources = {src for src, _ in lock_inputs.requirements(ROOT)}
    assert {p.name for p in ROOT.glob("requirements*.txt")} <= sources
    assert "setup.py:extras_require[ray]" in sources and "setup.py:install_requires" in sources


def test_every_requirement_is_locked_at_a_version_it_allows():
    versions = locked()
    for source, line in lock_inputs.requirements(ROOT):
        req = Requirement(line)
        name = canonical(req.name)
        assert name in versions, f"{line} ({source}) is not in requirements.lock: {FIX}"
        pins = [s.version for s in req.specifier if s.operator in ("==", "===")]
        for pin in pins:
            assert Version(versions[name]) == Version(pin), \
                f"{source} pins {req.name}=={pin}, requirements.lock has {versions[name]}: {FIX}"
        assert req.specifier.contains(versions[name], prereleases=True), \
            f"{line} ({source}) does not allow the locked {versions[name]}: {FIX}"


def test_the_extras_of_requirements_are_locked():
    """``ros-jazzy-rclpy[fastrtps]``: what the extra adds is in the lock (read from the installed metadata)."""
    versions = locked()
    checked = 0
    for source, line in lock_inputs.requirements(ROOT):
        req = Requirement(line)
        try:
            requires = importlib.metadata.requires(req.name) or []
        except importlib.metadata.PackageNotFoundError:
            continue
        for extra in req.extras:
            for dep in map(Requirement, requires):
                env = {"extra": extra, "python_version": "3.11", "sys_platform": "linux"}
                if dep.marker is not None and "extra" in str(dep.marker) and Marker(str(dep.marker)).evaluate(env):
                    assert canonical(dep.name) in versions, f"{dep.name} (from {line}, {source}) is not locked: {FIX}"
                    checked += 1
    if not checked and any(Requirement(line).extras for _, line in lock_inputs.requirements(ROOT)):
        pytest.skip("the requirements with extras are not installed here: run `bash scripts/setup.sh`")


def test_every_entry_is_an_exact_version_with_a_hash():
    text = LOCK.read_text(encoding="utf-8")
    entries = list(ENTRY.finditer(text))
    assert len(entries) > 50, "requirements.lock locks almost nothing"
    for match in entries:
        assert "--hash=sha256:" in match.group(3), f"{match.group(1)}=={match.group(2)} has no hash: {FIX}"
    starts = [line for line in text.splitlines() if line and not line.startswith((" ", "#"))]
    odd = [line for line in starts if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]*==\S+( \\)?", line)]
    assert not odd and len(starts) == len(entries), f"requirements.lock lines that are not 'name==version': {odd}"
    assert not re.search(r"^\s*-e\s|^\S+ @ ", text, re.MULTILINE), "requirements.lock must not hold -e or URLs"


def test_setup_installs_the_lock_with_hashes_and_its_stamp_covers_it():
    setup = (ROOT / "scripts" / "setup.sh").read_text(encoding="utf-8")
    assert re.search(r'pip install --quiet --require-hashes -r "\$lock"', setup)
    assert re.search(r'stamp_hash="\$\(cat "\$lock"', setup), "the stamp must hash requirements.lock"
    assert "--no-deps" in setup


@pytest.mark.skipif(not (Path(sys.prefix) / ".car_setup_stamp").exists(),
                    reason="not running in an environment made by scripts/setup.sh")
def test_the_environment_has_the_locked_versions():
    """A venv made by scripts/setup.sh holds exactly the lock's versions (one that predates the lock would not)."""
    wrong = []
    for name, version in locked().items():
        try:
            installed = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            installed = None
        if installed is None or Version(installed) != Version(version):
            wrong.append(f"{name}: locked {version}, installed {installed}")
    assert not wrong, f"run `bash scripts/setup.sh`: {wrong[:10]}"


def _copy_inputs(dst: Path) -> Path:
    for p in [*ROOT.glob("requirements*.txt"), ROOT / "setup.py"]:
        shutil.copy(p, dst / p.name)
    return dst


def test_the_staleness_check_sees_a_new_pin_and_ignores_comments(tmp_path):
    root = _copy_inputs(tmp_path)
    reqs = root / "requirements.txt"
    before = lock_inputs.inputs_hash(root)
    (root / "requirements.lock").write_text(f"# inputs-sha256: {before}\n")  # a fresh lock, whatever ROOT's is
    reqs.write_text("# a comment only\n" + reqs.read_text(encoding="utf-8").replace("\n", "  \n") + "\n\n")
    assert lock_inputs.inputs_hash(root) == before
    assert lock_inputs.main(["--check", str(root)]) == 0
    reqs.write_text(reqs.read_text(encoding="utf-8") + "some-new-package==1.0  # why\n")
    assert lock_inputs.inputs_hash(root) != before
    assert lock_inputs.main(["--check", str(root)]) == 1
    reqs.write_text(reqs.read_text(encoding="utf-8").replace("some-new-package==1.0", ""))
    setup = root / "setup.py"
    setup.write_text(setup.read_text(encoding="utf-8").replace('"ray==', '"ray>='))
    assert lock_inputs.inputs_hash(root) != before
