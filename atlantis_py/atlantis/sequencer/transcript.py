"""The transcript: the sequencer's events as the thesis prints them, and as JSON lines.

The text follows the appendix and 5.2.7 of the thesis (``-Invoking primitive
TOTO-FOLLOW-WALL...completed.``, ``Beginning cycle 14. Robot status is :MOVING.``); dashes give
the depth of the task that did it. The JSON lines carry the same events with their simulated time
stamps, for plots and replays.
"""

from __future__ import annotations

import json
from collections.abc import Iterable

from atlantis.sequencer.taskbin import Event


def _upper(name: object) -> str:
    return str(name).upper()


def lines(events: Iterable[Event], cycles: bool = False) -> list[str]:
    """The thesis-style transcript, one string a line; ``cycles`` adds the cycle banners."""
    out: list[str] = []
    for e in events:
        d = e.data
        dash = "-" * e.depth
        k = e.kind
        if k == "cycle":
            if cycles:
                out.append(f"Beginning cycle {e.cycle}. Robot status is :{d['status']}.")
                out.append(f"Time is {e.time:.2f}")
        elif k == "cycle-end":
            if cycles:
                out.append(f"Cycle complete. Robot status is: :{d['status']}.")
        elif k == "task-start":
            out.append(f"{dash}Invoking procedure {_upper(d['task'])}.")
        elif k == "task-end":
            word = {"completed": "completed.", "failed": "FAILED!"}.get(d["outcome"], "abandoned.")
            out.append(f"{dash}Procedure {_upper(d['task'])} {word}")
        elif k == "primitive-end":
            word = {"completed": "completed.", "failed": "FAILED!"}.get(d["outcome"], "terminated.")
            out.append(f"{dash}Invoking primitive {_upper(d['primitive'])}...{word}")
            if "state" in d:
                out.append(f"New state is: {d['state']}")
        elif k == "say":
            out.append(str(d["text"]))
        elif k == "set-parameter":
            out.append(
                f"{dash}Setting {_upper(d['channel'])} of {_upper(d['primitive'])} to {d['value']}."
            )
        elif k == "process-start":
            out.append(f"{dash}Starting process {_upper(d['process'])}.")
        elif k in ("process-result", "primitive-result"):
            what = "Process" if k == "process-result" else "Primitive"
            name = _upper(d["process" if k == "process-result" else "primitive"])
            posted = " ".join(d.get("asserts", ())) or "nothing"
            retracted = " ".join(d.get("retracts", ()))
            also = f", retracting {retracted}" if retracted else ""
            out.append(f"{dash}{what} {name} posted {posted}{also}.")
        elif k == "process-end":
            word = {"completed": "completed.", "failed": "FAILED!"}.get(d["outcome"], "stopped.")
            why = f" ({d['reason']})" if d["outcome"] == "failed" and d.get("reason") else ""
            out.append(f"{dash}Process {_upper(d['process'])} {word}{why}")
        elif k == "interrupt":
            out.append(
                f"{dash}*** {_upper(d['task'])} interrupted by {_upper(d['by'])}, "
                f"which needs {_upper(d['resource'])}."
            )
        elif k == "cleanup-start":
            out.append(f"{dash}Cleaning up {_upper(d['task'])}.")
        elif k == "cleanup-end":
            out.append(f"{dash}Clean-up of {_upper(d['task'])} done.")
        elif k == "resume":
            out.append(f"{dash}Resuming {_upper(d['task'])}.")
        elif k == "resource-wait":
            out.append(
                f"{dash}*** Waiting for {_upper(d['resource'])}, held by {_upper(d['holder'])}."
            )
        elif k == "cleanup-failed":
            out.append(f"{dash}*** Clean-up FAILED: " + " <- ".join(d["chain"]))
        elif k == "top-level-failure":
            out.append(f"*** Task {_upper(d['task'])} FAILED: " + " <- ".join(d["chain"]))
    return out


def text(events: Iterable[Event], cycles: bool = True) -> str:
    """The transcript as one string."""
    return "".join(line + "\n" for line in lines(events, cycles))


def jsonl(events: Iterable[Event]) -> str:
    """The events as JSON lines, keys sorted, so equal runs give equal bytes."""
    return "".join(json.dumps(e.as_json(), sort_keys=True) + "\n" for e in events)
