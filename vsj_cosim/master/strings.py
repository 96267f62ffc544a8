"""String variables in a run: their connections and records, exchanged through Python in both backends.

Strings cannot live in the numeric stores the loops step over, so each backend calls these hooks at the
same points of its call sequence (the compiled loop through a ctypes callback, only for scenarios with
String connections or records): push(position) right after the numeric push into that instance,
fetch(position) right after its numeric fetch, record(row) after each row. The values are copied out of
the FMU at each fetch (an FMU's string pointers are only valid until its next call)."""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..fmi.types import WARNING
from ..system.scenario import Scenario

if TYPE_CHECKING:
    from ..fmi.slaves import LoadedInstance


class StringFailure(Exception):
    def __init__(self, position: int, function: str, status: int):
        self.position, self.function, self.status = position, function, status


class StringExchange:
    def __init__(self, scenario: Scenario, order: list[str]):
        var = scenario.system.variables
        pos = {name: i for i, name in enumerate(order)}
        self.fetch_vrs: list[list[int]] = [[] for _ in order]
        self.push_map: list[list[tuple[int, tuple[int, int]]]] = [[] for _ in order]  # (dst vr, (src pos, vr))
        self.columns: list[tuple[str, tuple[int, int]]] = []
        for c in scenario.system.connections:
            s = var[c.src_instance][c.src_variable]
            if s.type != "String":
                continue
            d = var[c.dst_instance][c.dst_variable]
            self._want(pos[c.src_instance], s.vr)
            self.push_map[pos[c.dst_instance]].append((d.vr, (pos[c.src_instance], s.vr)))
        for ref in scenario.experiment.record:
            inst, name = ref.split(".", 1)
            info = var[inst][name]
            if info.type == "String":
                self._want(pos[inst], info.vr)
                self.columns.append((ref, (pos[inst], info.vr)))
        self.active = any(self.fetch_vrs) or any(self.push_map)
        self.store: dict[tuple[int, int], str] = {}
        self.records = {ref: np.empty(scenario.experiment.n_steps + 1, dtype=object) for ref, _ in self.columns}
        self.seq: list[LoadedInstance] = []

    def _want(self, position: int, vr: int) -> None:
        if vr not in self.fetch_vrs[position]:
            self.fetch_vrs[position].append(vr)

    def fetch(self, position: int) -> None:
        vrs = self.fetch_vrs[position]
        if vrs:
            rt = self.seq[position]
            try:
                values = rt.slave.getString(vrs)
            except Exception as exc:
                raise StringFailure(position, f"{rt.prefix}GetString", getattr(exc, "status", 3)) from None
            for vr, v in zip(vrs, values):
                self.store[position, vr] = v.decode("utf-8", errors="replace") if isinstance(v, bytes) else str(v)

    def push(self, position: int) -> None:
        pairs = self.push_map[position]
        if pairs:
            rt = self.seq[position]
            try:
                rt.slave.setString([vr for vr, _ in pairs], [self.store.get(src, "") for _, src in pairs])
            except Exception as exc:
                status = getattr(exc, "status", 3)
                if status > WARNING:
                    raise StringFailure(position, f"{rt.prefix}SetString", status) from None

    def record(self, row: int) -> None:
        for ref, key in self.columns:
            self.records[ref][row] = self.store.get(key, "")
