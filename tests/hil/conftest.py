"""Hardware-in-the-loop tests on a SocketCAN bus (vcan0).

Where this kernel has vcan0, the tests run here. Where it has no SocketCAN (AF_CAN missing), the
selected HIL tests run once inside a small VM whose stock kernel has vcan (tests/hil/vm/, booted
with qemu in software emulation) and each test here reports its result from the VM. Where neither
is possible every HIL test fails with the reason, unless SCAPE_HIL=skip opts out explicitly.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

HIL_DIR = Path(__file__).resolve().parent
REPO = HIL_DIR.parents[1]
VM_RUNNER = HIL_DIR / "vm" / "run_in_vm.sh"
# Import scape as installed, never from the source tree in the cwd (-P from Python 3.11 on).
SAFE_PATH_FLAG = "-P" if sys.version_info >= (3, 11) else "-I"
VM_TIMEOUT_S = int(os.environ.get("SCAPE_HIL_VM_TIMEOUT", "900"))


def pytest_sessionstart(session):  # noqa: ARG001
    if os.environ.get("SCAPE_HIL_IN_VM") == "1":
        import hil_support

        hil_support.start_early()


def precompile(paths: list[Path]) -> None:
    """The VM sees this tree read-only: compile the Python sources here so that it finds .pyc files
    (unchanged files are skipped quickly)."""
    for path in paths:
        if path.is_dir():
            subprocess.run([sys.executable, "-m", "compileall", "-q", "-j", "0", str(path)],
                           capture_output=True, check=False)


def vcan_here() -> bool:
    from scape import _core

    return _core.socketcan_available() and Path("/sys/class/net/vcan0").exists()


def vm_unavailable_reason() -> str | None:
    if shutil.which("qemu-system-x86_64") is None:
        return "qemu-system-x86_64 is missing (Debian package qemu-system-x86)"
    if not list(Path("/boot").glob("vmlinuz-*")):
        return "no kernel in /boot (Debian package linux-image-amd64)"
    if shutil.which("busybox") is None:
        return "busybox is missing (Debian package busybox-static)"
    return None


class _VmRun:
    """The HIL suite's one run inside the VM; results per test from its JUnit XML."""

    def __init__(self, nodeids: list[str], results: Path):
        self.nodeids = nodeids
        self.results = results
        self.outcomes: dict[str, tuple[str, str]] | None = None
        self.error: str | None = None

    def run(self) -> None:
        if self.outcomes is not None or self.error is not None:
            return
        self.results.mkdir(parents=True, exist_ok=True)
        junit = self.results / "junit.xml"
        junit.unlink(missing_ok=True)
        args = " ".join(f"'{n}'" for n in self.nodeids)
        command = (f"cd '{REPO}' && '{sys.executable}' {SAFE_PATH_FLAG} -m pytest -q -p no:cacheprovider -rfE "
                   f"-o junit_logging=system-out --junitxml=/tmp/out/junit.xml {args}")
        # scape is imported as installed (or from PYTHONPATH where the caller set one), never from
        # the source tree, which has no built extension.
        env = dict(os.environ)
        extra = [Path(p) / "scape" for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
        precompile([REPO / "scape", HIL_DIR] + extra)
        proc = subprocess.run(["sh", str(VM_RUNNER), str(self.results), command, str(VM_TIMEOUT_S)],
                              capture_output=True, text=True, env=env, timeout=VM_TIMEOUT_S + 120)
        (self.results / "host.log").write_text(proc.stdout + proc.stderr)
        if not junit.exists():
            tail = (proc.stdout + proc.stderr)[-3000:]
            self.error = f"the HIL VM produced no results (exit {proc.returncode}):\n{tail}"
            return
        self.outcomes = {}
        for case in ET.parse(junit).iter("testcase"):
            name = f"{case.get('classname', '')}.{case.get('name', '')}"
            outcome, message = "passed", ""
            for tag in ("failure", "error", "skipped"):
                node = case.find(tag)
                if node is not None:
                    outcome = tag
                    message = (node.get("message") or "") + "\n" + (node.text or "")
                    break
            self.outcomes[name] = (outcome, message)

    def result(self, item) -> tuple[str, str]:
        self.run()
        if self.error:
            return "error", self.error
        path = Path(str(item.fspath)).resolve().relative_to(REPO).with_suffix("")
        key = ".".join(path.parts) + "." + item.name
        return self.outcomes.get(key, ("error", f"no result for {key} in the VM's report"))


def pytest_collection_modifyitems(config, items):
    hil = [i for i in items if HIL_DIR in Path(str(i.fspath)).resolve().parents]
    for item in hil:
        item.add_marker(pytest.mark.hil)
    if not hil or os.environ.get("SCAPE_HIL_IN_VM") == "1" or vcan_here():
        return
    if os.environ.get("SCAPE_HIL", "").lower() == "skip":
        for item in hil:
            item.add_marker(pytest.mark.skip(reason="SCAPE_HIL=skip: hardware-in-the-loop tests opted out"))
        return
    reason = vm_unavailable_reason()
    results = REPO / "build" / "hil-vm" / "results"
    vm = _VmRun([i.nodeid for i in hil], results)

    def replace(item):
        def runtest():
            if reason is not None:
                pytest.fail(f"no SocketCAN on this kernel (no vcan0) and the HIL VM cannot run: {reason}. "
                            "Install it (make system-deps) or set SCAPE_HIL=skip to opt out.", pytrace=False)
            outcome, message = vm.result(item)
            if outcome == "skipped":
                pytest.skip(f"in the VM: {message.strip()}")
            if outcome != "passed":
                pytest.fail(f"in the HIL VM ({results}): {message.strip()}", pytrace=False)

        item.runtest = runtest

    for item in hil:
        replace(item)
