#!/usr/bin/env python3
"""Read every .vtu file of a folder (recursively) with meshio and print a summary.

Checks that triax's VTK output is readable outside ParaView. Usage:

    pip install meshio
    python3 tools/check_vtk_meshio.py runs/<test>/vtk

Prints one line per file: "<name>: <n> points, <cell type> <count> ...; point data
[...]; cell data [...]" and exits non-zero if a file cannot be read or an array's
length does not match its points or cells.
"""
import pathlib
import sys

import meshio


def main() -> int:
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    folder = pathlib.Path(sys.argv[1])
    files = sorted(folder.rglob("*.vtu"))
    if not files:
        print(f"no .vtu files under {folder}")
        return 1
    failed = False
    for path in files:
        try:
            mesh = meshio.read(path)
        except Exception as exc:  # noqa: BLE001 - report any reader failure
            print(f"{path.name}: UNREADABLE: {exc}")
            failed = True
            continue
        n = len(mesh.points)
        cells = ", ".join(f"{block.type} {len(block.data)}" for block in mesh.cells)
        for name, values in mesh.point_data.items():
            if len(values) != n:
                print(f"{path.name}: point array {name} has {len(values)} values for {n} points")
                failed = True
        for name, blocks in mesh.cell_data.items():
            for block, values in zip(mesh.cells, blocks):
                if len(values) != len(block.data):
                    print(f"{path.name}: cell array {name} has {len(values)} values")
                    failed = True
        print(
            f"{path.name}: {n} points, {cells}; point data {sorted(mesh.point_data)};"
            f" cell data {sorted(mesh.cell_data)}"
        )
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
