"""Mass balance: ``charged = present + removed (+ consumed)`` checked at output frames::

    - type: mass_balance
      log: balance.csv           # optional CSV: one row per check
      when: null                 # a trigger (checked after the step); default: at every
                                 # output frame step (step_count % output_every == 0)
      tolerance: 1.0e-9          # relative mass residual allowed (round-off)
      on_failure: raise          # or warn (appends to sim.messages)

What it checks, from the boundary ledger (:mod:`._common`) and the kernel's removal log
``sim.removed``:

* count: particles charged (present at the start + inserted) = present + removed,
  exactly (integers);
* mass: charged = present + removed + consumed, where consumed is the mass shrinking at
  constant density took away, to ``tolerance`` x charged mass (the sums run in different
  orders, so the residual is round-off, ~1e-16 x the number of particles).

Each check is kept in ``rows`` (time, step, counts and masses, removed mass by reason);
``last`` is the latest. The rows, the log and the ledger are checkpointed, so a resumed
run keeps its books. A checkpoint without them (written by a version that kept no
operation state) restarts the books from the particles present at the resume, with a
note in ``sim.messages``.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from granflow.interfaces import Operation, PluginConfig
from granflow.io.output import RemovalReason
from granflow.plugin.fields import Positive
from granflow.plugin.schedule import TriggerSpec

from ._common import CsvLog, is_frame_step, ledger, where

_COLUMNS = ["time", "step", "charged_count", "present_count", "removed_count",
            "charged_mass", "present_mass", "removed_mass", "consumed_mass", "mass_residual",
            "outlet_mass", "plugin_mass", "left_domain_mass"]


class MassBalanceError(RuntimeError):
    """The mass balance does not close."""


class MassBalance(Operation):
    summary = "checks charged = present + removed (+ consumed) in count and mass at frames"

    class Config(PluginConfig):
        type: Literal["mass_balance"] = "mass_balance"
        when: TriggerSpec | None = Field(None, description="steps to check at (default: "
                                         "every output frame)")
        tolerance: Positive = Field(1e-9, description="relative mass residual allowed [-], "
                                    "> 0")
        on_failure: Literal["raise", "warn"] = Field(
            "raise", description="a failed check stops the run (raise) or warns (warn)")
        log: str | None = Field(None, description="CSV file of the balance at each check "
                                "(relative to the working directory)")

    def attach(self, sim: Any) -> None:
        self.ledger = ledger(sim)
        self.rows: list[dict[str, float]] = []
        self.last: dict[str, float] | None = None
        self._log = CsvLog(self.config.log, _COLUMNS)
        self._last_step = int(sim.step_count)
        self.check(sim, defer_log=True)

    def state_dict(self) -> dict[str, Any]:
        return {"rows": self.rows, "last_step": self._last_step,
                "log": self._log.state_dict(), "ledger": self.ledger.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if not state:  # a checkpoint without operation state: after_step rebases
            return
        self.rows = [dict(r) for r in state["rows"]]
        self.last = self.rows[-1] if self.rows else None
        self._last_step = int(state["last_step"])
        self._log.load_state_dict(state["log"])
        self.ledger.load_state_dict(state["ledger"])

    def after_step(self, sim: Any) -> None:
        c = self.config
        if sim.step_count != self._last_step + 1:
            # resumed from a checkpoint that holds no ledger (see load_state_dict)
            self.ledger.rebase(sim)
            sim.messages.append(
                f"{where(sim, self)}: resumed at step {sim.step_count - 1}; the mass balance "
                f"restarts from the {sim.state.n} particles present (the checkpoint holds "
                f"no operation state)")
        self._last_step = int(sim.step_count)
        due = (c.when.fires(int(sim.step_count) - 1, float(sim.time) - float(sim.dt),
                            float(sim.dt)) if c.when is not None else is_frame_step(sim))
        if due:
            self.check(sim)

    def check(self, sim: Any, defer_log: bool = False) -> dict[str, float]:
        b = self.ledger.balance(sim)
        by = self.ledger.removed_by_reason
        row = {"time": float(sim.time), "step": int(sim.step_count), **b,
               "outlet_mass": by.get(int(RemovalReason.OUTLET), [0, 0.0])[1],
               "plugin_mass": by.get(int(RemovalReason.REMOVED_BY_PLUGIN), [0, 0.0])[1],
               "left_domain_mass": by.get(int(RemovalReason.LEFT_DOMAIN), [0, 0.0])[1]}
        self.rows.append(row)
        self.last = row
        self._log.row([row[k] for k in _COLUMNS], defer=defer_log)
        scale = max(abs(b["charged_mass"]), 1e-300)
        bad = []
        if b["count_residual"] != 0:
            bad.append(f"count: charged {b['charged_count']} != present {b['present_count']}"
                       f" + removed {b['removed_count']}")
        if abs(b["mass_residual"]) > self.config.tolerance * scale:
            bad.append(f"mass: charged {b['charged_mass']:.12g} kg != present "
                       f"{b['present_mass']:.12g} + removed {b['removed_mass']:.12g} + "
                       f"consumed {b['consumed_mass']:.12g} (residual "
                       f"{b['mass_residual']:.3g} kg)")
        if bad:
            text = (f"{where(sim, self)}: mass balance fails at t = {sim.time:.6g} s "
                    f"(step {sim.step_count}): " + "; ".join(bad))
            if self.config.on_failure == "raise":
                raise MassBalanceError(text)
            sim.messages.append("warning: " + text)
        return row
