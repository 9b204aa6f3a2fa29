"""How a run ended, and what each command's exit status means: one enum, one table.

The runner sets a run's status, ``summary.json`` and the sweeps' rows carry its
value, the sweep report counts by it and the CLI turns it into an exit status.
Nothing else spells a status or an exit code.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from enum import Enum, IntEnum
from types import MappingProxyType


class RunStatus(Enum):
    """How a run ended; the value is what summary.json and results.csv say."""

    COMPLETED = "completed"
    JACKKNIFE = "jackknife"
    DIVERGED = "diverged"
    COLLISION = "collision"
    TIPPED = "tipped"
    STALLED = "stalled"
    MISSED_GOAL = "missed_goal"
    NO_PLAN = "no_plan"
    INVALID = "invalid"
    ERROR = "error"
    INTERRUPTED = "interrupted"

    @property
    def meaning(self) -> str:
        """One line saying what the status means."""
        return MEANINGS[self]

    @property
    def succeeded(self) -> bool:
        """The run succeeded: it completed (``success`` in the sweeps, exit status 0)."""
        return self is RunStatus.COMPLETED

    @property
    def failed(self) -> bool:
        """The run failed: every status but completed and interrupted.

        Jackknife, divergence, collision, tipping, stall and a missed goal are failures of
        the vehicles, no plan one of the planner; invalid and error are runs that could
        not be judged.
        """
        return self not in (RunStatus.COMPLETED, RunStatus.INTERRUPTED)

    @property
    def no_outcome(self) -> bool:
        """The run gave no vehicle outcome to judge: it could not start, raised or blew up."""
        return self in (RunStatus.INVALID, RunStatus.ERROR, RunStatus.DIVERGED)


MEANINGS = MappingProxyType({
    RunStatus.COMPLETED: "the run lasted its whole duration, or its PoI reached the end of "
                         "an open path, with no failure on the way",
    RunStatus.JACKKNIFE: "a hitch angle passed run.jackknife_limit; the run stopped there",
    RunStatus.DIVERGED: "the PoI left the path by more than run.divergence_path_error, a "
                        "command or the state stopped being finite, or MuJoCo warned",
    RunStatus.COLLISION: "a vehicle touched an obstacle, or the UAV's hull came closer to the "
                         "ground than run.uav_clearance (the reason names the first contact, "
                         "its time and bodies); the run stops there if run.stop_on has it",
    RunStatus.TIPPED: "a body's roll or pitch passed run.tip_angle, or one of its wheels was "
                      "off the ground for longer than run.wheel_off_time (the reason names the "
                      "body, the angle or the wheel, and the time); the run stopped there",
    RunStatus.STALLED: "the PoI advanced less than run.stall_fraction of |V_e| run.stall_time "
                       "along the path in run.stall_time s; the run stops there if "
                       "run.stop_on has it",
    RunStatus.MISSED_GOAL: "the scenario has a run.goal and its element (the PoI, or the "
                           "tractor with run.goal_element) ended the path outside "
                           "run.goal_tolerance or run.goal_heading_tolerance of it, or the run "
                           "ended before the path did",
    RunStatus.NO_PLAN: 'a planned path ([path] kind = "planned") found no plan: the planner '
                       "failed or ran past planner.budget, at the start or at a replan, or the "
                       "run needed more than planner.max_replans replans (the reason says "
                       "which, and when); everything driven so far is kept",
    RunStatus.INVALID: "the scenario was refused before the run (a sweep's row)",
    RunStatus.ERROR: "the controller raised, or returned what the interface does not allow "
                     "(the reason names the controller, the time and the fault), or the UAV "
                     "camera's frame could not show the floor (the reason says when); "
                     "everything logged so far is kept. A sweep's row: its run raised (the "
                     "reason says where)",
    RunStatus.INTERRUPTED: "Ctrl-C stopped the run; everything logged so far is kept",
})


def tally(statuses: Iterable[RunStatus]) -> str:
    """'N succeeded, M failed (k jackknife, ...)': runs counted by ``succeeded`` and ``failed``.

    The failures are broken down by status, in the enum's order; interrupted
    runs, neither, are counted after them.
    """
    counts = Counter(statuses)
    ok = sum(n for s, n in counts.items() if s.succeeded)
    bad = [(s, counts[s]) for s in RunStatus if s.failed and counts[s]]
    text = f"{ok} succeeded, {sum(n for _, n in bad)} failed"
    if bad:
        text += " (" + ", ".join(f"{n} {s.value}" for s, n in bad) + ")"
    if counts[RunStatus.INTERRUPTED]:
        text += f", {counts[RunStatus.INTERRUPTED]} interrupted"
    return text


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Ctrl-C raises KeyboardInterrupt, so both keep what was computed."""


class ExitCode(IntEnum):
    """Exit status of ``marv-sim``."""

    OK = 0
    RUN_FAILED = 1
    BAD_INPUT = 2
    RUN_ERROR = 3
    OS_ERROR = 74
    INTERRUPTED = 130
    TERMINATED = 143


EXIT_MEANINGS = MappingProxyType({
    ExitCode.OK: "done; a run completed",
    ExitCode.RUN_FAILED: "a run failed: jackknife, divergence, collision, tipping, stall, a "
                         "missed goal or no plan (all its files are written; status and "
                         "reason say what happened and when)",
    ExitCode.BAD_INPUT: "bad input: one line names the file, the key or flag, the value and "
                        "what is allowed; nothing was written",
    ExitCode.RUN_ERROR: "a run stopped on an error (status error): its controller raised or "
                        "returned what the interface does not allow, or the UAV camera "
                        "could not show the floor; all its files are written, and the "
                        "reason names the controller or the camera, the time and the fault",
    ExitCode.OS_ERROR: "the system refused a read or a write (disk full, read-only folder, "
                       "name too long, ...): one line names the file and the reason; earlier "
                       "files of the same name are kept",
    ExitCode.INTERRUPTED: "interrupted by Ctrl-C (SIGINT); what was computed is kept",
    ExitCode.TERMINATED: "terminated by SIGTERM; what was computed is kept, as for Ctrl-C",
})


def exit_code(status: RunStatus) -> ExitCode:
    """The exit status of a command whose run ended with `status`."""
    if status is RunStatus.COMPLETED:
        return ExitCode.OK
    if status is RunStatus.INTERRUPTED:
        return ExitCode.INTERRUPTED
    if status is RunStatus.INVALID:
        return ExitCode.BAD_INPUT
    if status is RunStatus.ERROR:
        return ExitCode.RUN_ERROR
    return ExitCode.RUN_FAILED
