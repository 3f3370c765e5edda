"""The transfer table of docs/transfer.md, from ``scape-transfer --json`` files kept in run
directories: ``RUN/transfer.json`` (the loopback bus, with the simulation beside it) and, where it
exists, ``RUN/transfer_vcan.json`` (over vcan in the HIL VM)."""
from __future__ import annotations

from pathlib import Path

from scape.input_files import InputFileError, read_json_object, require_keys
from scape.report.tables import method_order
from scape.run_dir import RunDirError, read_config

LOOPBACK, VCAN = "transfer.json", "transfer_vcan.json"
COLUMNS = ("method", "env", "seed", "sim overall", "robot overall (loopback)", "robot / sim",
           "robot task", "robot safe", "peak force mean / max (N)", "faults", "vcan overall")
# What the table reads of a summary (scape.cli.transfer.summarise).
SUMMARY_KEYS = ("episodes", "overall_success", "task_success", "safe", "force_peak_mean",
                "force_peak_max", "faults")


def _read(path: Path) -> dict | None:
    """The ``summary`` of a ``scape-transfer --json`` file; None when there is none."""
    if not path.exists():
        return None
    what = "a scape-transfer --json file"
    try:
        data = read_json_object(path, what)
        require_keys(path, data, ("summary",), what)
        summary = data["summary"]
        if not isinstance(summary, dict) or not isinstance(summary.get("robot"), dict):
            raise InputFileError(f"{path} is not {what} (no robot summary)")
        require_keys(path, summary["robot"], SUMMARY_KEYS, what)
    except InputFileError as error:
        raise RunDirError(str(error)) from None
    return summary


def _rate(summary: dict, key: str) -> str:
    rate, (low, high) = summary[key]
    return f"{rate:.2f} [{low:.2f}, {high:.2f}] (n {summary['episodes']})"


def _row(run: Path) -> list[str] | None:
    loopback = _read(run / LOOPBACK)
    if loopback is None:
        return None
    train = read_config(run)
    robot, sim, vcan = loopback["robot"], loopback.get("sim"), _read(run / VCAN)
    ratio = loopback.get("overall_ratio")
    return [str(train.get("method", "?")), str(train.get("env", "?")), str(train.get("seed", "?")),
            _rate(sim, "overall_success") if sim else "-", _rate(robot, "overall_success"),
            f"{ratio:.2f}" if ratio is not None else "-",
            f"{robot['task_success'][0]:.2f}", f"{robot['safe'][0]:.2f}",
            f"{robot['force_peak_mean']:.2f} / {robot['force_peak_max']:.2f}", str(robot["faults"]),
            _rate(vcan["robot"], "overall_success") if vcan else "-"]


def transfer_table(runs: list[Path]) -> str | None:
    """The markdown table over the runs that hold a ``transfer.json``; None when none does."""
    rows = [r for r in (_row(run) for run in runs) if r is not None]
    if not rows:
        return None
    rows.sort(key=lambda r: (r[1], method_order(r[0]), r[2]))
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"
