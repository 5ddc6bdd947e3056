"""One reference executed on the nominal robot and on every plant of a model set
(docs/execution.md, "From the command line"): the ExecutionSet the CLI writes and prints, and the
execution columns of a summary row (evaluation/run.EXECUTION_COLUMNS).

The nominal plant is the planning robot itself (plant = model); the plants of a set are built
from it (model/plants.py). Every plant runs the same reference under the same settings, with the
nominal robot as the controller's model. "Worst" is over every plant executed, the nominal one
included: exec_plant names the plant of the largest path error, and each exec_* figure is the
worst of that figure over the plants (the largest error, share, demand, settling and completion
time), so a row's figures may come from different plants."""

import math
import re
from dataclasses import dataclass
from pathlib import Path

from ..errors import TotpError, one_line
from .execute import execute
from .metrics import Execution
from .reference import Reference, reference_as_written
from .settings import ExecutionSettings

NOMINAL = "nominal"   # the name of the planning robot as a plant
OWN_SET = "robot"     # --plants robot: the robot's own model set (plants.toml beside its robot.toml)
NOT_SETTLED = math.inf   # exec_settling_time / exec_completion_time of a plant not settled within the window


def plant_set(robot, text):
    """The model set named by `text` for `robot` (model/plant_file.load_model_set): a file path or
    a name, or "robot" for the robot's own plants.toml; None for None (the nominal plant only)."""
    if text is None:
        return None
    from ..model.plant_file import load_model_set
    return load_model_set(None if str(text) == OWN_SET else text, robot)


def model_set_path(robot, text):
    """--model-set TEXT as the Scenario takes it: "robot" -> the path of the robot's own
    plants.toml (a file not found: PlantFileError naming it), anything else unchanged."""
    if text is None or str(text) != OWN_SET:
        return text
    from ..model.plant_file import find_model_set
    return str(find_model_set(None, robot))


def slug(name: str, taken=()) -> str:
    """A file-name part for a plant name: lower case, '+' -> plus, a '-' before a digit -> minus,
    '%' -> pct, any other run of characters outside [a-z0-9] -> '_' ("payload +20 %" ->
    "payload_plus20_pct"); made unique against `taken` with _2, _3, ..."""
    text = str(name).lower().replace("+", " plus").replace("%", " pct")
    text = re.sub(r"-(?=\s*\d)", " minus", text)
    base = re.sub(r"[^a-z0-9]+", "_", text).strip("_") or "plant"
    out, k = base, 2
    while out in taken or out == NOMINAL:
        out, k = f"{base}_{k}", k + 1
    return out


@dataclass
class PlantRun:
    """One plant's execution: its name (NOMINAL for the planning robot), its file-name slug ("" for
    the nominal: execution.csv), what differs from the model, and the Execution (None: it failed,
    `reason` says why)."""
    name: str
    slug: str
    summary: str
    execution: Execution | None = None
    reason: str = ""

    @property
    def ok(self) -> bool:
        return self.execution is not None

    @property
    def metrics(self) -> dict:
        return self.execution.metrics if self.execution is not None else {}

    @property
    def file_name(self) -> str:
        return "execution.csv" if not self.slug else f"execution_{self.slug}.csv"


@dataclass
class ExecutionSet:
    """The executions of one reference on the nominal plant and the plants of a model set."""
    settings: ExecutionSettings
    runs: list
    reference: Reference
    model_set: str = ""          # the model-set file the plants came from ("" : the nominal plant only)
    description: str = ""        # the model set's description
    asked: str | None = None     # the plant set as asked (--plants)

    @property
    def nominal(self) -> PlantRun:
        return self.runs[0]

    @property
    def executed(self) -> list:
        return [r for r in self.runs if r.ok]

    @property
    def failed(self) -> list:
        return [r for r in self.runs if not r.ok]

    @property
    def worst(self) -> PlantRun | None:
        """The plant of the largest path error (the first of equals, in order: nominal first)."""
        done = self.executed
        return max(done, key=lambda r: r.metrics["path_error_max_mm"]) if done else None

    def reason(self) -> str:
        return "; ".join(f"{r.name}: {r.reason}" for r in self.failed)

    def plants_text(self) -> str:
        return NOMINAL + (f" + {len(self.runs) - 1} of {Path(self.model_set).name}" if self.model_set else "")

    def columns(self) -> dict:
        """The execution columns of a summary row (evaluation/run.EXECUTION_COLUMNS)."""
        done = self.executed
        worst = self.worst
        row = blank_columns()
        row.update(exec_plants=self.plants_text(), exec_rate_hz=float(self.reference.rate),
                   exec_mode=self.settings.mode, exec_setpoints=self.settings.setpoints, exec_reason=self.reason())
        if not done:
            return row

        def top(key):
            vals = [r.metrics[key] for r in done]
            vals = [NOT_SETTLED if v is None else v for v in vals]
            return max(vals)
        row.update(exec_plant=worst.name, exec_path_error_max_mm=worst.metrics["path_error_max_mm"],
                   exec_path_error_nominal_mm=self.nominal.metrics.get("path_error_max_mm", ""),
                   exec_path_error_rms_mm=top("path_error_rms_mm"),
                   exec_orientation_error_max_deg=top("orientation_error_max_deg"),
                   exec_saturated_share=top("saturated_share"), exec_worst_demand_pct=top("worst_demand_pct"),
                   exec_settling_time=top("settling_time"), exec_completion_time=top("completion_time"))
        return row

    def as_dict(self) -> dict:
        """execution.json's body (without provenance): settings, reference, plants and their
        metrics, the worst plant and the summary columns."""
        ref = self.reference
        worst = self.worst
        return {"settings": self.settings.as_dict(),
                "reference": {"T": float(ref.T), "rate_hz": float(ref.rate), "rows": int(ref.t.size),
                              "ticks": int(ref.ticks)},
                "plant_set": {"asked": self.asked, "file": self.model_set or None, "description": self.description},
                "plants": [{"name": r.name, "file": r.file_name if r.ok else None, "differs": r.summary,
                            "ok": r.ok, "reason": r.reason, "metrics": r.metrics} for r in self.runs],
                "worst": None if worst is None else {"plant": worst.name,
                                                     "path_error_max_mm": worst.metrics["path_error_max_mm"]},
                "summary": self.columns()}


def blank_columns(reason: str = "") -> dict:
    """The execution columns of a row without an execution (every cell empty but the reason)."""
    from ..evaluation.run import EXECUTION_COLUMNS
    row = {c: "" for c in EXECUTION_COLUMNS}
    row["exec_reason"] = reason
    return row


def execute_on_plants(reference: Reference, robot, path, model_set=None, settings: ExecutionSettings | None = None,
                      errors: str = "raise", asked=None) -> ExecutionSet:
    """Execute `reference` on the nominal robot, then on every plant of `model_set` (a ModelSet, a
    file or name, "robot", or None: the nominal plant only). errors="raise": a plant whose
    execution is refused (an ExecutionError: too few sub-steps for its friction, say) raises, as a
    TotpError naming the plant; "record": it becomes a failed PlantRun with its reason and the
    others go on."""
    from ..model.plants import plant_robot
    settings = settings or ExecutionSettings()
    ms = plant_set(robot, model_set) if (model_set is None or isinstance(model_set, (str, Path))) else model_set
    specs = list(ms.plants) if ms is not None else []
    runs, taken = [PlantRun(NOMINAL, "", "the planning robot: plant = model")], set()
    for spec in specs:
        s = slug(spec.name, taken)
        taken.add(s)
        runs.append(PlantRun(spec.name, s, spec.summary()))
    targets = [robot] + [plant_robot(robot, spec) for spec in specs]
    for run, plant in zip(runs, targets):
        try:
            run.execution = execute(reference, robot, path, plant, settings)
        except TotpError as exc:
            if errors == "raise":
                which = "the nominal plant" if run.name == NOMINAL else f"plant {run.name!r}"
                raise TotpError(f"execution on {which}: {one_line(exc)}") from None
            run.reason = one_line(exc)
    if asked is None and isinstance(model_set, (str, Path)):
        asked = str(model_set)
    return ExecutionSet(settings, runs, reference, model_set=str(ms.source) if ms is not None else "",
                        description=ms.description if ms is not None else "", asked=asked)


def execute_result(result, plants, settings, asked):
    """run --execute (evaluation.run.RunResult): the run's trajectory_<rate>hz.csv, as written, executed on the nominal plant
    and the plants (each failure recorded, the others go on); the execution columns into the run's
    row. None when there is no trajectory (a failed solve): the row's exec_reason says so."""
    if not (result.solution.ok and result.check is not None and result.check.controller is not None):
        result.row.update(blank_columns(f"not run: no trajectory (status {result.solution.status})"))
        return None
    ref = reference_as_written(result.check.controller, result.problem.n)
    exset = execute_on_plants(ref, result.problem.robot, result.problem.path, plants, settings, errors="record",
                              asked=asked)
    result.row.update(exset.columns())
    return exset
