"""The instruction mix of a binary's run under callgrind: how many of each mnemonic executed,
per control period, with the floating-point moves, scalar and packed arithmetic summed
(benches/README.md, round 3).

    cargo build --release -p quadctl-core --example profile_flight
    valgrind --tool=callgrind --dump-instr=yes --compress-pos=no --compress-strings=no \\
        --callgrind-out-file=cg.out target/release/examples/profile_flight
    python3 benches/instruction_mix.py cg.out target/release/examples/profile_flight 40001

The counts of `cg.out` are per instruction address; `objdump -d` of the same binary names the
instruction at each (a position-independent binary loaded at 0 by valgrind; code outside it,
such as libc's, is counted apart).
"""

from __future__ import annotations

import collections
import re
import subprocess
import sys

FP_MOVES = r"(movapd|movsd|movupd|unpck.pd|shufpd|movaps|movups|movhpd|movlpd)$"
SCALAR_FP = r"(add|sub|mul|div|sqrt|min|max)sd$"
PACKED_FP = r"(add|sub|mul|div|sqrt|min|max)pd$"
FP_LOGIC = r"(and|or|xor|andn)p[ds]$"


def counts_by_address(path: str) -> collections.Counter[int]:
    """Executed instructions per address; the cost lines after `calls=` (a callee's inclusive
    cost) are skipped."""
    counts: collections.Counter[int] = collections.Counter()
    after_call = False
    with open(path) as f:
        for line in f:
            if line.startswith("calls="):
                after_call = True
                continue
            m = re.match(r"^(0x[0-9a-f]+) \d+ (\d+)", line)
            if m and not after_call:
                counts[int(m.group(1), 16)] += int(m.group(2))
            after_call = False
    return counts


def mnemonics(binary: str) -> dict[int, str]:
    out = subprocess.run(["objdump", "-d", "--no-show-raw-insn", binary], capture_output=True, text=True, check=True)
    found = {}
    for line in out.stdout.splitlines():
        m = re.match(r"^\s*([0-9a-f]+):\s+(\S+)", line)
        if m:
            found[int(m.group(1), 16)] = m.group(2)
    return found


def main() -> None:
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    path, binary, periods = sys.argv[1], sys.argv[2], int(sys.argv[3])
    counts, names = counts_by_address(path), mnemonics(binary)
    mix: collections.Counter[str] = collections.Counter()
    outside = 0
    for address, n in counts.items():
        if address in names:
            mix[names[address]] += n
        else:
            outside += n
    total = sum(mix.values())
    print(f"{total / periods:9.1f} instructions a period in the binary, {outside / periods:.1f} outside it")
    for name, n in mix.most_common(16):
        print(f"  {name:<10} {n / periods:9.1f}")
    for label, pattern in [
        ("floating-point moves and shuffles", FP_MOVES),
        ("scalar floating-point arithmetic", SCALAR_FP),
        ("packed floating-point arithmetic", PACKED_FP),
        ("floating-point bitwise", FP_LOGIC),
    ]:
        n = sum(v for k, v in mix.items() if re.match(pattern, k))
        print(f"{label:<36} {n / periods:9.1f}")


if __name__ == "__main__":
    main()
