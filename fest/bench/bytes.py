"""Where the bytes of EST and F-EST go, and what a struct-of-arrays layout would need.

``fest bench`` (measure ``bytes_per_unit``) writes this into its profile file for the
structures it measured (and, last, the bytes of their packed copies,
:mod:`fest.structures.packed`): the deep bytes by Python type
(:func:`fest.structures.sequence.deep_sizeof`), the counts of stored items, dict entries and
heap records, and an estimate, from those counts, of the bytes of the same items in
fixed-width typed columns (int32 ids and stamps, float64 psi, xi and R; columns counted
full, a lower bound) plus the index that finds a child by (node, action), a tuple by (node,
state) and so on: with Python dicts of int keys (their per-entry cost measured here), with a
numpy open-addressing table (int64 keys, load at most 1/2) and with an optimistic one (int32
keys, load at most 3/4). The per-look-up time of each index is measured against today's
dicts, since the agent loop does such look-ups at every step, and the verdict (would the
rewrite reach the goals, at what cost per step) is computed from these numbers.
"""

from __future__ import annotations

import gc
import io
import timeit
import tracemalloc
from collections.abc import Mapping
from typing import Any

import numpy as np

from fest.settings import Settings
from fest.structures.est import ExtendedSequenceTree
from fest.structures.sequence import deep_sizeof

__all__ = ["BYTES_GOAL", "INT32", "LOOKUPS", "RATIO_TOLERANCE", "dict_entry_bytes", "item_counts",
           "lookup_seconds", "soa_estimate", "table_bytes", "write_bytes_profile"]

#: The bytes-per-unit goal of measure ``bytes_per_unit``, which the estimate is compared with.
BYTES_GOAL = 16
#: How far F-EST/EST in packed bytes may be from F-EST/EST in units (measure ``bytes_vs_units``).
RATIO_TOLERANCE = 0.15
#: Bytes of an int32 id or stamp; float64 values are 8.
INT32 = 4
#: Look-ups per timed call of :func:`lookup_seconds`.
LOOKUPS = 20_000


def item_counts(structure: Any, by_type: Mapping[str, list[int]]) -> dict[str, int]:
    """The stored items of ``structure``, the dict entries that hold them and its heap records.

    ``item_counts()`` of the structure (EST: ``nodes``, ``tuples``; F-EST: ``nodes``,
    ``tree_edges``, ``leaves``, ``graph_nodes``, ``links``, ``entries``, ``labels``);
    ``dict_entries`` over every dict the structure reaches (``by_type``:
    :func:`fest.structures.sequence.deep_sizeof` of it), ``heap_records`` (all, stale ones
    included) and ``live_records`` of the lazy clocks (``clock_records()``; 0 under eager
    decay).
    """
    counts = structure.item_counts()
    counts["dict_entries"] = sum(row[2] for name, row in by_type.items()
                                 if name in ("dict", "defaultdict"))
    clocks = structure.clock_records()
    counts["heap_records"], counts["live_records"] = clocks["queued"], clocks["live"]
    return counts


def dict_entry_bytes(n: int) -> float:
    """Measured bytes per entry of a dict of ``n`` distinct int keys to distinct int values.

    The ids of a struct-of-arrays layout as Python ints (above the small-int cache): the
    dict's table and both int objects, by ``tracemalloc`` around building it.
    """
    n = max(n, 1)
    gc.collect()
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        index = {1_000_000 + 7 * i: 2_000_000 + i for i in range(n)}
        after = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    del index
    return (after - before) / n


def table_bytes(n: int, key_bytes: int = 8, value_bytes: int = INT32,
                max_load: float = 0.5) -> tuple[int, float]:
    """(bytes, load factor) of a numpy open-addressing table holding ``n`` keys.

    A power-of-two number of slots, grown by doubling when the load would pass
    ``max_load``; each slot an int64 key and an int32 value (one array each).
    """
    slots = 8
    while n > slots * max_load:
        slots *= 2
    return slots * (key_bytes + value_bytes), n / slots


#: Row width of each item in typed columns (bytes): eager, and the lazy stamp added.
#: EST node/edge: action, parent id (int32), psi; tuple: k values (int32), node id, xi, R.
#: F-EST tree edge: value, parent id; leaf: parent id, F-EST node id, xi, R; graph node:
#: label id, graph id; link: two graph-node ids; entry: link id, graph-node id, R, xi;
#: interned label: variable, value.
def _rows(k: int) -> dict[str, tuple[int, bool]]:
    """(bytes of a row, has a lazy stamp) per item, ``k`` the number of variables."""
    return {"nodes": (2 * INT32 + 8, True), "tuples": (k * INT32 + INT32 + 16, True),
            "tree_edges": (2 * INT32, False), "leaves": (2 * INT32 + 16, True),
            "graph_nodes": (2 * INT32, False), "links": (2 * INT32, False),
            "entries": (2 * INT32 + 16, True), "labels": (2 * INT32, False)}


#: The items each index finds: EST a child by (node, action) and a tuple by (node, state);
#: F-EST a child by (node, action), a tree child by (tree node, value), a graph node by
#: (graph, label), a link by (from, to) and an entry by (graph node, link).
_INDEXED = ("nodes", "tuples", "tree_edges", "graph_nodes", "links", "entries")


def soa_estimate(counts: Mapping[str, int], k: int, lazy: bool,
                 per_dict_entry: float) -> dict[str, float]:
    """Bytes of the counted items in a struct-of-arrays layout, with each kind of index.

    Parameters
    ----------
    counts : mapping
        :func:`item_counts` of a structure.
    k : int
        Number of state variables.
    lazy : bool
        Adds an int32 stamp per decaying item and a heap of (expiry, id) int32 pairs, one
        per live record, with a quarter of slack for stale records.
    per_dict_entry : float
        Measured bytes per entry of a dict of int keys (:func:`dict_entry_bytes`).

    Returns
    -------
    dict
        ``columns``, ``heap``, ``dict_index``, ``table_index`` (bytes), ``table_load`` (the
        mean load factor of the numpy tables, weighted by slots), ``compact_table_index``
        (the optimistic table: int32 keys, grown at load 3/4).
    """
    columns = 0
    for item, (width, stamped) in _rows(k).items():
        columns += counts.get(item, 0) * (width + (INT32 if lazy and stamped else 0))
    heap = int(counts["live_records"] * 2 * INT32 * 1.25) if lazy else 0
    indexed = [counts[item] for item in _INDEXED if item in counts]
    tables = [table_bytes(n) for n in indexed]
    slots = sum(b for b, _ in tables) / (8 + INT32)
    return {"columns": columns, "heap": heap, "dict_index": sum(indexed) * per_dict_entry,
            "table_index": sum(b for b, _ in tables),
            "table_load": sum(indexed) / slots if slots else 0.0,
            "compact_table_index": sum(table_bytes(n, INT32, INT32, 0.75)[0] for n in indexed)}


def _probe(keys: np.ndarray, values: np.ndarray, mask: int, key: int) -> int:
    """Linear probing in a numpy open-addressing table (-1: empty slot)."""
    h = (key * 0x9E3779B1) & mask
    while True:
        found = keys[h]
        if found == key:
            return int(values[h])
        if found == -1:
            return -1
        h = (h + 1) & mask


def _table(index: Mapping[int, int]) -> tuple[np.ndarray, np.ndarray, int]:
    """``index`` as a numpy open-addressing table: (keys, values, mask)."""
    size = table_bytes(len(index))[0] // 12
    keys = np.full(size, -1, dtype=np.int64)
    values = np.zeros(size, dtype=np.int32)
    for key, value in index.items():
        h = (key * 0x9E3779B1) & (size - 1)
        while keys[h] != -1:
            h = (h + 1) & (size - 1)
        keys[h], values[h] = key, value
    return keys, values, size - 1


def lookup_seconds(est: ExtendedSequenceTree, number: int = LOOKUPS) -> dict[str, float]:
    """Seconds per look-up on a root child of ``est``: today's dicts against the two indexes.

    ``child/children`` is today's ``node.children.get(action)``; ``tuple/continuation``
    today's ``node.continuation.get(state)``. ``*/dict`` is a Python dict of int keys
    (``node_id * A + action``; ``node_id * |S| + the state's mixed-radix index``, computed
    at each look-up as the agent would), ``*/table`` :func:`_probe` in a numpy
    open-addressing table of the same keys. Each is the best of 5 timeit runs of
    ``number`` look-ups of stored items.
    """
    root = est.root
    a, edge = next(iter(root.children.items()))
    node = edge.child
    state = next(iter(node.continuation))
    n_actions = max(root.children) + 1
    radix = [max(s[i] for s in node.continuation) + 1 for i in range(len(state))]
    strides = [int(np.prod(radix[i + 1:])) for i in range(len(radix))]
    n_states = int(np.prod(radix))
    node_id = 12_345

    def state_key(s: tuple[int, ...]) -> int:
        return node_id * n_states + sum(v * w for v, w in zip(s, strides, strict=True))

    children = {node_id * n_actions + b: 1_000 + b for b in root.children}
    tuples = {state_key(s): 2_000 + i for i, s in enumerate(node.continuation)}
    child_table, tuple_table = _table(children), _table(tuples)
    cases = {"child/children": lambda: root.children.get(a),
             "child/dict": lambda: children.get(node_id * n_actions + a),
             "child/table": lambda: _probe(*child_table, node_id * n_actions + a),
             "tuple/continuation": lambda: node.continuation.get(state),
             "tuple/dict": lambda: tuples.get(state_key(state)),
             "tuple/table": lambda: _probe(*tuple_table, state_key(state))}
    return {name: min(timeit.repeat(call, number=number, repeat=5)) / number
            for name, call in cases.items()}


def write_bytes_profile(stream: io.TextIOBase, structures: Mapping[str, Any],
                        number: int = LOOKUPS) -> dict[str, Any]:
    """Write where the bytes go and the struct-of-arrays estimate of each structure.

    Parameters
    ----------
    stream : text stream
    structures : mapping
        ``"<domain>/<name>/<decay>" -> structure`` (EST or F-EST).
    number : int
        Look-ups per timing (:func:`lookup_seconds`).

    Returns
    -------
    dict
        Per key: ``units``, ``bytes``, ``counts``, ``soa`` (:func:`soa_estimate`), and
        ``"lookup"``: the per-look-up seconds of the first structure.
    """
    out: dict[str, Any] = {}
    largest = max((s.size() for s in structures.values()), default=1)
    per_entry = dict_entry_bytes(largest)
    stream.write(f"\n### where the bytes go (deep_sizeof by Python type; a dict of int keys "
                 f"to int values measured at {per_entry:.0f} B/entry)\n")
    for key, structure in structures.items():
        by_type: dict[str, list[int]] = {}
        total = deep_sizeof(structure, skip=(Settings,), by_type=by_type)
        units = structure.size()
        counts = item_counts(structure, by_type)
        k = structure.n_variables or 0
        soa = soa_estimate(counts, k, structure.decay_mode == "lazy", per_entry)
        out[key] = {"units": units, "bytes": total, "counts": counts, "soa": soa}
        stream.write(f"\n## {key}: {units} units, {total} B ({total / max(units, 1):.1f} "
                     "B/unit)\n")
        stream.write("   type                    objects      bytes   B/unit  share\n")
        for name, (n, b, _) in sorted(by_type.items(), key=lambda item: -item[1][1])[:12]:
            stream.write(f"   {name:<22} {n:>8} {b:>10} {b / max(units, 1):>8.1f} "
                         f"{b / max(total, 1):>6.1%}\n")
        stream.write("   counts: " + ", ".join(f"{n} {v}" for n, v in counts.items()) + "\n")
        per_unit = {name: (soa["columns"] + soa["heap"] + soa[index]) / max(units, 1)
                    for name, index in _INDEXES.items()}
        out[key]["soa_per_unit"] = per_unit
        stream.write(
            f"   struct of arrays: columns {soa['columns']} B + heap {soa['heap']} B = "
            f"{per_unit['none']:.1f} B/unit; with dict indexes ({soa['dict_index']:.0f} B) "
            f"{per_unit['dict']:.1f}; numpy tables ({soa['table_index']} B, load "
            f"{soa['table_load']:.2f}) {per_unit['table']:.1f}; int32-key tables at load "
            f"<= 0.75 ({soa['compact_table_index']} B) {per_unit['compact']:.1f} B/unit "
            f"(goal {BYTES_GOAL})\n")
    factors = _write_ratios(stream, out)
    _write_verdict(stream, out, factors)
    _write_packed(stream, structures)
    est = next((s for s in structures.values()
                if isinstance(s, ExtendedSequenceTree) and s.root.children), None)
    if est is not None:
        seconds = lookup_seconds(est, number)
        out["lookup"] = seconds
        stream.write("\n### per look-up (an EST root child; x: over today's dict of the "
                     "structure)\n")
        for what, today in (("child", "child/children"), ("tuple", "tuple/continuation")):
            stream.write(f"   {what}: " + ", ".join(
                f"{name.split('/')[1]} {seconds[name] * 1e9:.0f} ns "
                f"({seconds[name] / seconds[today]:.1f}x)"
                for name in seconds if name.startswith(what)) + "\n")
        # actions_at looks the state up in every root child at every step
        extra = len(est.root.children) * (seconds["tuple/table"]
                                          - seconds["tuple/continuation"])
        stream.write(f"   actions_at at every step: {len(est.root.children)} tuple look-ups "
                     f"(one per root child), +{extra * 1e6:.1f} us per step with the numpy "
                     "table, before the cursor's child look-ups while a sequence is active\n")
    return out


#: The estimates of :func:`write_bytes_profile`: no index, and each kind of index.
_INDEXES = {"none": "heap", "dict": "dict_index", "table": "table_index",
            "compact": "compact_table_index"}


def _write_ratios(stream: io.TextIOBase, rows: Mapping[str, Any]) -> dict[str, list[float]]:
    """F-EST/EST in units and in each estimate's bytes, per domain and decay; returns, per
    estimate, (F-EST/EST bytes) / (F-EST/EST units) of every case."""
    factors: dict[str, list[float]] = {}
    stream.write("\n### F-EST/EST, units against bytes (today, and each struct-of-arrays "
                 "estimate)\n")
    for key in rows:
        domain, name, mode = key.split("/")
        other = f"{domain}/est/{mode}"
        if name != "fest" or other not in rows or not rows[other]["units"]:
            continue  # no EST to compare with, or an empty one (a tiny run)
        fest, est = rows[key], rows[other]
        units = max(fest["units"], 1) / est["units"]
        ratios = {"today": fest["bytes"] / max(est["bytes"], 1)}
        ratios.update({index: (fest["soa_per_unit"][index] * fest["units"])
                       / max(est["soa_per_unit"][index] * est["units"], 1e-12)
                       for index in _INDEXES})
        stream.write(f"   {domain} {mode}: units {units:.2f}; bytes " + ", ".join(
            f"{index} {r:.2f} (x{r / units:.2f})" for index, r in ratios.items()) + "\n")
        for index, r in ratios.items():
            factors.setdefault(index, []).append(r / units)
    return factors


def _write_packed(stream: io.TextIOBase, structures: Mapping[str, Any]) -> None:
    """The bytes of each structure's packed copy (``pack().nbytes``: the same items in flat
    arrays, built, not estimated), and F-EST/EST in those bytes against units."""
    stream.write(f"\n### packed copies (structure.pack(): nbytes of its arrays; goal "
                 f"{BYTES_GOAL} B/unit)\n")
    packed = {key: (s.size(), s.pack().nbytes) for key, s in structures.items()}
    for key, (units, nbytes) in packed.items():
        stream.write(f"   {key}: {nbytes} B for {units} units, "
                     f"{nbytes / max(units, 1):.2f} B/unit\n")
    for key, (units, nbytes) in packed.items():
        domain, name, mode = key.split("/")
        est = packed.get(f"{domain}/est/{mode}")
        if name != "fest" or est is None or not est[0]:
            continue
        by_units, by_bytes = units / est[0], nbytes / max(est[1], 1)
        stream.write(f"   {domain} {mode}: F-EST/EST units {by_units:.2f}, packed bytes "
                     f"{by_bytes:.2f} (x{by_bytes / by_units:.2f})\n")


def _write_verdict(stream: io.TextIOBase, rows: Mapping[str, Any],
                   factors: Mapping[str, list[float]]) -> None:
    """Whether each struct-of-arrays estimate reaches the goals, from the measured counts."""
    per_unit = [row["soa_per_unit"] for row in rows.values()]
    stream.write(f"\n### would a struct-of-arrays layout reach the goals? (<= {BYTES_GOAL} "
                 f"B/unit for every structure measured; F-EST/EST bytes within "
                 f"{RATIO_TOLERANCE:.0%} of units)\n")
    for index in _INDEXES:
        worst = max(p[index] for p in per_unit)
        off = max((abs(f - 1) for f in factors.get(index, ())), default=float("nan"))
        label = "columns only, no index (not usable)" if index == "none" else index
        stream.write(f"   {label}: worst {worst:.1f} B/unit "
                     f"({'reaches' if worst <= BYTES_GOAL else 'misses'}); bytes ratio off the "
                     f"units ratio by up to {off:.0%} "
                     f"({'within' if off <= RATIO_TOLERANCE else 'misses'} "
                     f"{RATIO_TOLERANCE:.0%})\n")

