"""Mass balance: ``charged = present + removed (+ consumed)`` checked at output frames::

    - type: mass_balance
      log: true                  # also a CSV copy of its record stream, beside the output
      name: mass_balance         # the record stream (default: mass_balance)
      when: null                 # a trigger (checked after the step); default: at every
                                 # output frame (every output.every and the last step)
      tolerance: 1.0e-9          # relative mass residual allowed (round-off)
      on_failure: raise          # or warn (appends to sim.messages)

What it checks, from the boundary ledger (:mod:`._common`) and the kernel's removal log
``sim.removed``:

* count: particles charged (present at the start + inserted) = present + removed,
  exactly (integers);
* mass: charged = present + removed + consumed, where consumed is the mass shrinking at
  constant density took away, to ``tolerance`` x charged mass (the sums run in different
  orders, so the residual is round-off, ~1e-16 x the number of particles).

Checked: at t = 0, at every firing of ``when`` (default: every output frame), and at the
last step (the final state). Each check is kept in ``rows``; ``last`` is the latest.

Recorded: one record per check in the record stream ``mass_balance`` (or ``name``) of the
output, and with ``log: true`` as CSV beside it (``OUT_mass_balance.csv``):
``charged_count``, ``present_count``, ``removed_count`` [-]; ``charged_mass``,
``present_mass``, ``removed_mass``, ``consumed_mass`` and ``mass_residual`` [kg]; the
removed mass by reason, ``outlet_mass``, ``plugin_mass`` and ``left_domain_mass`` [kg].

The rows and the ledger are checkpointed, so a resumed run keeps its books. A checkpoint
without them (written by a version that kept no operation state) restarts the books from
the particles present at the resume, with a note in ``sim.messages``.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from granflow.interfaces import Operation, OutputVariable, PluginConfig
from granflow.io.output import RemovalReason
from granflow.plugin.fields import Positive
from granflow.plugin.operation_support import (
    LogSwitch,
    StreamName,
    log_field,
    open_stream,
    stream_name_field,
    where,
)
from granflow.plugin.schedule import TriggerSpec

from ._common import ledger

#: the stream's variables: (name, units, long name); counts are integers
_RECORDED = [
    ("charged_count", "1", "particles charged: present at the start and inserted since"),
    ("present_count", "1", "particles present"),
    ("removed_count", "1", "particles removed"),
    ("charged_mass", "kg", "mass charged"),
    ("present_mass", "kg", "mass present"),
    ("removed_mass", "kg", "mass removed"),
    ("consumed_mass", "kg", "mass taken away by shrinking at constant density"),
    ("mass_residual", "kg", "charged - present - removed - consumed mass"),
    ("outlet_mass", "kg", "mass removed as outflow"),
    ("plugin_mass", "kg", "mass removed by plugins"),
    ("left_domain_mass", "kg", "mass removed on leaving the domain")]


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
        name: StreamName | None = stream_name_field("mass_balance")
        log: LogSwitch = log_field()

    def attach(self, sim: Any) -> None:
        self.ledger = ledger(sim)
        self.rows: list[dict[str, float]] = []
        self.last: dict[str, float] | None = None
        self._stream = open_stream(sim, self, "mass_balance", [
            OutputVariable(name, ("time",), units, long_name,
                           "i8" if name.endswith("_count") else "f8")
            for name, units, long_name in _RECORDED])
        self._last_step = int(sim.step_count)
        self.check(sim)  # the state at t = 0: recorded once the output is open

    def state_dict(self) -> dict[str, Any]:
        return {"rows": self.rows, "last_step": self._last_step,
                "ledger": self.ledger.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if not state:  # a checkpoint without operation state: after_step rebases
            return
        self.rows = [dict(r) for r in state["rows"]]
        self.last = self.rows[-1] if self.rows else None
        self._last_step = int(state["last_step"])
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
                            float(sim.dt)) if c.when is not None else sim.is_frame_step())
        if due or sim.step_count == sim.total_steps:  # the final state is always checked
            self.check(sim)

    def check(self, sim: Any) -> dict[str, float]:
        b = self.ledger.balance(sim)
        by = self.ledger.removed_by_reason
        row = {"time": float(sim.time), "step": int(sim.step_count), **b,
               "outlet_mass": by.get(int(RemovalReason.OUTLET), [0, 0.0])[1],
               "plugin_mass": by.get(int(RemovalReason.REMOVED_BY_PLUGIN), [0, 0.0])[1],
               "left_domain_mass": by.get(int(RemovalReason.LEFT_DOMAIN), [0, 0.0])[1]}
        self.rows.append(row)
        self.last = row
        sim.output.record(sim, self._stream, {k: row[k] for k, _, _ in _RECORDED})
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
