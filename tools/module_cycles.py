#!/usr/bin/env python3
"""Module cycles in a crate (issue 21: "no module imports another that
imports it back"): reads every `.rs` file under SRC, takes the modules each
one names (`crate::a`, `crate::a::b`, `use crate::{a, b}`, `super::x`),
and prints the pairs that name each other and the cycles between top-level
modules (strongly connected components). Exit status 1 when there is one.

    tools/module_cycles.py [SRC]        (default crates/triax/src)
"""
import os
import re
import sys


def modules(root):
    mods = {}
    for dirpath, _, files in os.walk(root):
        for f in files:
            if f.endswith(".rs"):
                rel = os.path.relpath(os.path.join(dirpath, f), root)[:-3]
                name = rel.replace("/mod", "").replace("/", "::")
                if name not in ("lib", "main"):
                    with open(os.path.join(dirpath, f)) as fh:
                        mods[name] = re.sub(r"//.*", "", fh.read())
    return mods


def references(name, text, names):
    out = set()
    for m in re.finditer(r"crate::([a-z_]+)(?:::([a-z_]+))?", text):
        a, b = m.group(1), m.group(2)
        if b and f"{a}::{b}" in names:
            out.add(f"{a}::{b}")
        elif a in names:
            out.add(a)
    for m in re.finditer(r"use crate::\{([^}]*)\}", text):
        for part in m.group(1).split(","):
            head = part.strip().split("::")[0]
            if head in names:
                out.add(head)
    parent = name.rsplit("::", 1)[0] if "::" in name else None
    for m in re.finditer(r"super::([a-z_]+)", text):
        cand = f"{parent}::{m.group(1)}" if parent else m.group(1)
        out.add(cand if cand in names else parent or cand)
    out.discard(name)
    return out & names


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else "crates/triax/src"
    mods = modules(root)
    names = set(mods)
    graph = {n: references(n, t, names) for n, t in mods.items()}
    pairs = sorted((a, b) for a in graph for b in graph[a] if a in graph.get(b, ()) and a < b)
    top = lambda n: n.split("::")[0]
    g = {}
    for a, bs in graph.items():
        for b in bs:
            if top(a) != top(b):
                g.setdefault(top(a), set()).add(top(b))
    index, low, stack, on, comps, counter = {}, {}, [], set(), [], [0]
    sys.setrecursionlimit(10000)

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in g.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(sorted(comp))

    for v in list(g):
        if v not in index:
            visit(v)
    print(f"{root}: {len(mods)} modules; pairs naming each other: {pairs or 'none'}; "
          f"cycles between top-level modules: {comps or 'none'}")
    sys.exit(1 if pairs or comps else 0)


if __name__ == "__main__":
    main()
