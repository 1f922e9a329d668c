#!/usr/bin/env python3
"""Where a render spends its time, by stage of the book's TraceRay, for both backends.

The kernels are inlined into one function, so a profile by symbol says nothing. This script
reads a profile by instruction address (callgrind's instruction counts, or perf's time
samples), asks addr2line for the chain of inlined functions at each address, and files the
address under the first stage function found in that chain, innermost first, so the shadow
test's sphere intersections count as shadow tests, not as intersection.

    cargo build --release --target-dir target/prof   # with CARGO_PROFILE_RELEASE_DEBUG=line-tables-only
    valgrind --tool=callgrind --dump-instr=yes --compress-strings=no --compress-pos=no \
        --callgrind-out-file=cg.out target/prof/release/raypack render --threads 1 ...
    benches/stage-profile.py target/prof/release/raypack callgrind cg.out

    perf record -e cpu-clock -F 20000 -o perf.data -- target/prof/release/raypack render ...
    benches/stage-profile.py target/prof/release/raypack perf perf.data

Prints one row per stage: its instructions (callgrind) or time samples (perf), and its share
of the trace, the part of the run that the render's Mrays/s figure times.
"""

import os
import re
import subprocess
import sys
from collections import Counter

# (stage, pattern on an inlined frame, `folder/file::function` with the packet suffix `_n`
# dropped: `packet/shade::pow_n` is `packet/shade::pow`). The innermost frame of the chain that
# matches a pattern gives the address its stage (the sphere test inside `occluded` is a shadow
# test); "trace control" is what is left of TraceRay (masks, the bounce loop, selects).
STAGES = [
    ("shadow tests", r"/geometry::occluded$"),
    ("intersection (closest hit)", r"/geometry::closest_hit$"),
    ("pow", r"/shade::(masked_)?pow$"),
    ("diffuse term", r"/shade::diffuse_term$"),
    ("specular term (without pow)", r"/shade::specular_term$"),
    ("lighting: loop, shadow rays", r"/shade::compute_lighting$"),
    ("normal, point, view", r"/trace::of$"),
    ("material gather", r"/soa::gather$"),
    ("reflection set-up", r"/trace::reflected_ray$"),
    ("combine", r"/trace::combine$"),
    ("trace control", r"/trace::trace_ray$"),
    ("primary rays, rows", r"(/trace::primary|/camera::direction|/trace::trace_primaries|/samples::directions|/ray::extend_from)$"),
]


# What the render's timing leaves out: the film's conversion to 8 bits, the image file, the
# command line.
UNTIMED = "film, output, driver (untimed)"


def samples_from_callgrind(path, binary):
    """Instruction counts per address of `binary`, from a callgrind file written with
    --dump-instr=yes --compress-strings=no --compress-pos=no."""
    counts = Counter()
    in_binary = False
    skip_next = False
    with open(path) as f:
        for line in f:
            if line.startswith("ob="):
                in_binary = line[3:].strip() == binary
            elif line.startswith("calls="):
                skip_next = True  # the next cost line is the call's inclusive cost
            elif line.startswith("0x"):
                if skip_next:
                    skip_next = False
                    continue
                if in_binary:
                    address, _line, cost = line.split()
                    counts[int(address, 16)] += int(cost)
    total = int(re.search(r"^summary: (\d+)", open(path).read(), re.M).group(1))
    return counts, total


def samples_from_perf(path, binary):
    """Time samples per address of `binary` (symbol address + offset), from perf.data."""
    symbols = {}
    for line in subprocess.run(
        ["nm", "--defined-only", binary], capture_output=True, text=True, check=True
    ).stdout.splitlines():
        address, _kind, name = line.split(maxsplit=2)
        symbols.setdefault(name, int(address, 16))
    script = subprocess.run(
        ["perf", "script", "-i", path, "-F", "ip,sym,symoff,dso", "--no-demangle"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    counts = Counter()
    total = 0
    for line in script.splitlines():
        total += 1
        m = re.match(r"\s*[0-9a-f]+ (\S+)\+0x([0-9a-f]+) \((.*)\)", line)
        if m and m.group(3) == binary and m.group(1) in symbols:
            counts[symbols[m.group(1)] + int(m.group(2), 16)] += 1
    return counts, total


def inline_chains(binary, addresses):
    """For each address, its inlined frames innermost first, each `folder/file::function`."""
    query = "".join(f"{a:#x}\n" for a in addresses)
    out = subprocess.run(
        ["addr2line", "-e", binary, "-a", "-f", "-i", "-C"],
        input=query,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.splitlines()
    # Per address: its line, then per frame a function name and the frame's file:line.
    chains, current, function = {}, None, None
    for line in out:
        if line.startswith("0x"):
            current = chains.setdefault(int(line, 16), [])
        elif function is None:
            function = line
        else:
            name = re.sub(r"<.*>$", "", function).split("::")[-1]
            where = "/".join(line.split(":")[0].removesuffix(".rs").split("/")[-2:])
            current.append(re.sub(r"_n$", "", f"{where}::{name}"))
            function = None
    return chains


def stage_of(chain):
    for frame in chain:
        for stage, pattern in STAGES:
            if re.search(pattern, frame):
                return stage
    return UNTIMED


def main():
    if len(sys.argv) != 4 or sys.argv[2] not in ("callgrind", "perf"):
        sys.exit(__doc__)
    binary, kind, path = sys.argv[1:]
    binary = os.path.realpath(binary)  # as callgrind and perf name it
    reader = samples_from_callgrind if kind == "callgrind" else samples_from_perf
    counts, total = reader(path, binary)
    chains = inline_chains(binary, sorted(counts))
    by_stage = Counter()
    for address, count in counts.items():
        by_stage[stage_of(chains.get(address, []))] += count
    traced = sum(count for stage, count in by_stage.items() if stage != UNTIMED)
    unit = "instructions" if kind == "callgrind" else "samples"
    print(f"{total} {unit} in all, {traced} in the trace (the timed part)")
    print(f"| stage | {unit} | of the trace |")
    print("|---|---:|---:|")
    for stage, count in by_stage.most_common():
        if stage != UNTIMED:
            print(f"| {stage} | {count} | {100 * count / traced:.1f}% |")
    print(f"| ({UNTIMED}) | {by_stage[UNTIMED]} | |")


if __name__ == "__main__":
    main()
