#!/usr/bin/env python3
"""Tiles a peer-benchmark packing (shared/peers: a `# box x0 y0 z0 x1 y1 z1`
line, then `x y z r` per sphere) nx x ny x nz times into one box, for the
scaling curve of docs/benchmarks.md: the same dense packing at 4x, 12x, 32x
the particles, without a generation run of a million spheres. Only the outer
six walls remain: the spheres that bore on an inner wall now meet the next
tile's, and the packing relaxes there, so the contacts per particle fall
as the run goes (the bench prints them at its end; docs/benchmarks.md).

    tools/bench/tile.py IN NX NY NZ OUT
"""
import sys


def main() -> None:
    src, nx, ny, nz, dst = sys.argv[1], *map(int, sys.argv[2:5]), sys.argv[5]
    with open(src) as f:
        head = f.readline().split()
        assert head[:2] == ["#", "box"], f"{src}: no `# box` line"
        x0, y0, z0, x1, y1, z1 = map(float, head[2:8])
        rows = [line for line in f if line.strip()]
    lx, ly, lz = x1 - x0, y1 - y0, z1 - z0
    with open(dst, "w") as out:
        out.write("# box %.9e %.9e %.9e %.9e %.9e %.9e\n"
                  % (x0, y0, z0, x0 + nx * lx, y0 + ny * ly, z0 + nz * lz))
        for i in range(nx):
            for j in range(ny):
                for k in range(nz):
                    for line in rows:
                        x, y, z, r = map(float, line.split())
                        out.write("%.9e %.9e %.9e %.9e\n"
                                  % (x + i * lx, y + j * ly, z + k * lz, r))
    print(f"{dst}: {len(rows) * nx * ny * nz} spheres ({nx} x {ny} x {nz} tiles of {src})")


if __name__ == "__main__":
    main()
