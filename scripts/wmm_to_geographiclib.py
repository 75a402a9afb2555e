#!/usr/bin/env python3
"""Converts NOAA's World Magnetic Model coefficient file (WMM.COF) into
GeographicLib's MagneticModel format: NAME.wmm (text metadata) and
NAME.wmm.cof (binary coefficients).

    python3 scripts/wmm_to_geographiclib.py data/magnetic/WMM2025.COF \\
        data/magnetic wmm2025

The .wmm.cof file is GeographicLib's: an 8-character ID, then for the main
field and for its secular variation, the degree N and order M as 4-byte
little-endian ints and the cosine (g) and sine (h) coefficients as 8-byte
little-endian doubles in column-major order (m = 0..M, n = m..N; the sine
terms without m = 0), Schmidt semi-normalized, nT and nT/year, the degree 0
term zero. The output is a pure function of the input: the test
`wmm_conversion` reruns this script and compares the bytes with the files
committed beside the coefficients.
"""
import argparse
import re
import struct
import sys

HEADER = re.compile(r"^\s*(\d+(?:\.\d*)?)\s+(WMM-\d{4})\s+(\d\d/\d\d/\d{4})\s*$")


def read_cof(path):
    with open(path, encoding="ascii") as f:
        lines = f.read().split("\n")
    m = HEADER.match(lines[0])
    if not m:
        sys.exit(f"{path}:1: expected a header 'EPOCH WMM-YYYY MM/DD/YYYY', "
                 f"found {lines[0]!r}")
    epoch, name, released = float(m.group(1)), m.group(2), m.group(3)
    coeffs = {}
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip() or set(line.strip()) == {"9"}:
            continue
        fields = line.split()
        if len(fields) != 6:
            sys.exit(f"{path}:{number}: expected n m g h g_dot h_dot, "
                     f"found {line!r}")
        n, order = int(fields[0]), int(fields[1])
        coeffs[(n, order)] = tuple(float(x) for x in fields[2:])
    degree = max(n for n, _ in coeffs)
    for n in range(1, degree + 1):
        for order in range(n + 1):
            if (n, order) not in coeffs:
                sys.exit(f"{path}: coefficient n={n} m={order} missing")
    return epoch, name, released, degree, coeffs


def pack(degree, coeffs, g_index, h_index):
    out = struct.pack("<ii", degree, degree)
    c = []
    for order in range(degree + 1):
        for n in range(order, degree + 1):
            c.append(0.0 if n == 0 else coeffs[(n, order)][g_index])
    s = []
    for order in range(1, degree + 1):
        for n in range(order, degree + 1):
            s.append(coeffs[(n, order)][h_index])
    return out + struct.pack(f"<{len(c)}d", *c) + struct.pack(f"<{len(s)}d", *s)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("cof")
    ap.add_argument("out_dir")
    ap.add_argument("name")
    args = ap.parse_args()
    epoch, name, released, degree, coeffs = read_cof(args.cof)
    year = int(epoch)
    model_id = (name.replace("-", "") + "A")[:8].ljust(8, "A")
    month, day, release_year = released.split("/")
    meta = "\n".join([
        "WMMF-1",
        f"Name            {args.name}",
        f"Description     World Magnetic Model {year}",
        "URL             https://www.ncei.noaa.gov/products/world-magnetic-model",
        "Publisher       National Centers for Environmental Information (NOAA)"
        " and British Geological Survey",
        f"ReleaseDate     {release_year}-{month}-{day}",
        f"DataVersion     1",
        "Radius          6371200",
        "NumModels       1",
        f"Epoch           {year}",
        "DeltaEpoch      5",
        f"MinTime         {year}",
        f"MaxTime         {year + 5}",
        "MinHeight       -1000",
        "MaxHeight       850000",
        "",
        "# The coefficients",
        "Normalization   Schmidt",
        "ByteOrder       Little",
        f"ID              {model_id}",
        "",
    ])
    with open(f"{args.out_dir}/{args.name}.wmm", "w", encoding="ascii",
              newline="\n") as f:
        f.write(meta)
    with open(f"{args.out_dir}/{args.name}.wmm.cof", "wb") as f:
        f.write(model_id.encode("ascii"))
        f.write(pack(degree, coeffs, 0, 1))  # g, h at the epoch (nT)
        f.write(pack(degree, coeffs, 2, 3))  # their rates (nT/year)
    return 0


if __name__ == "__main__":
    sys.exit(main())
