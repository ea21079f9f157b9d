#!/usr/bin/env bash
# What bounds the compact one-body step: llvm-mca's model of this CPU (Zen 3) run on the loop of
# steps as the release build compiled it, for the three one-body workloads of bench/instructions.sh
# (N = 11: the driven body, the frictionless ring, and the driven body's friction without its
# drive). Static and noise-free, like the instruction counts; it ranks variants of one loop.
#
# Usage: bench/mca.sh [driven|frictionless|undriven ...]   (needs valgrind, objdump, python3,
#        llvm-mca; MCA=/path/to/llvm-mca, default /usr/bin/llvm-mca-14; MCA_ARGS="-timeline
#        -bottleneck-analysis" for more of llvm-mca's report; the loops' text stays in
#        $target/mca/<workload>.s for llvm-mca by hand)
#
# How the loop is found: callgrind counts every instruction's executions on a run of 2·10⁵ steps
# (the bench body with t_end / 10); the loop of steps is the back edge whose range executes the
# most instructions among those run at least half as often as the most executed one, and one
# iteration's path is walked from its head, at each branch the way taken on most steps. Each
# line printed:
#   cycles/step   llvm-mca's cycles an iteration (300 iterations; the clock's cycles, not ns)
#   throughput    llvm-mca's block reciprocal throughput: the busiest pipe's cycles an iteration
#   chain         the longest loop-carried dependency chain alone, in llvm-mca's latencies (no
#                 limit on issue), a stack slot's reload waiting for its store in the loop
#   busiest       the pipe with the most cycles of work an iteration
# Two corrections to the text llvm-mca reads, both of what it is given, not of its model:
# a load-op instruction (`vaddpd 0x40(%rsp),%ymm1,%ymm2`) is split into the load and the register
# form (llvm-mca counts the load's 7 cycles from the register operand too, which put every
# friction-band compare's load on the chain), the load going to the destination, or to one of
# ymm16-31 (never used by the loop: the model only renames them) where the destination is a
# source; and branches go to the loop's head (llvm-mca does not follow them).
set -euo pipefail
cd "$(dirname "$0")/.."
mca=${MCA:-/usr/bin/llvm-mca-14}
for tool in valgrind objdump python3 "$mca"; do
    if ! command -v "$tool" >/dev/null; then
        echo "error: $tool is not installed" >&2
        exit 1
    fi
done
workloads=("$@")
if [ ${#workloads[@]} -eq 0 ]; then
    workloads=(driven frictionless undriven)
fi
for w in "${workloads[@]}"; do
    case "$w" in
        driven | frictionless | undriven) ;;
        *)
            echo "error: a workload is one of driven, frictionless, undriven, got '$w'" >&2
            exit 2
            ;;
    esac
done
cargo build --release --bin larvamech -p larvamech-cli >&2
target=${CARGO_TARGET_DIR:-target}
bin="$target/release/larvamech"
out="$target/mca"
mkdir -p "$out"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# The bench bodies cut to 2·10⁵ steps; `undriven`: the driven body without its drive.
python3 - "$tmp" <<'EOF'
import re, sys
tmp = sys.argv[1]
def short(s):
    s = re.sub(r'(?m)^t_end = .*$', 't_end = 200.0', s)
    return re.sub(r'(?m)^record_every = .*$', 'record_every = 200000', s)
driven = short(open('bench/one_body_driven.toml').read())
open(f'{tmp}/driven.toml', 'w').write(driven)
open(f'{tmp}/frictionless.toml', 'w').write(short(open('bench/one_body_frictionless.toml').read()))
undriven = re.sub(r'(?s)\[\[drive\]\].*?(?=^\[)', '', driven, flags=re.M)
assert '[[drive]]' not in undriven and '[run]' in undriven
open(f'{tmp}/undriven.toml', 'w').write(undriven)
EOF
cat >"$tmp/loop.py" <<'EOF'
import collections, re, subprocess, sys
# The loop of steps of `binary` from a callgrind file: one iteration's path, as llvm-mca's input.
cg, binary, name = sys.argv[1:4]
counts = collections.Counter()
ob, skip = None, False
for line in open(cg):
    if line.startswith('ob='):
        ob = line[3:].strip()
    elif line.startswith('calls='):
        skip = True  # the next cost line is the call's inclusive cost
    elif line.startswith('0x'):
        if skip:
            skip = False
        elif ob == binary or (ob and ob.endswith('/' + binary.split('/')[-1])):
            p = line.split()
            counts[int(p[0], 16)] += int(p[-1])
top = max(counts.values())
hot = sorted(a for a, n in counts.items() if 2 * n >= top)
dis = subprocess.run(['objdump', '-d', '--no-show-raw-insn', '--start-address=%#x' % hot[0],
                      '--stop-address=%#x' % (hot[-1] + 16), binary],
                     capture_output=True, text=True, check=True).stdout
ins, order = {}, []
for line in dis.splitlines():
    m = re.match(r'^\s*([0-9a-f]+):\s+(\S.*)$', line)
    if m:
        a = int(m.group(1), 16)
        ins[a] = re.sub(r'\s*<[^>]*>$', '', re.sub(r'\s*#.*$', '', m.group(2)).strip())
        order.append(a)
succ = dict(zip(order, order[1:]))
is_hot = lambda a: 2 * counts.get(a, 0) >= top
def jump(t):
    m = re.match(r'^(j\w+)\s+([0-9a-f]+)$', t)
    return (m.group(1), int(m.group(2), 16)) if m else None
edges = []
for a in order:
    j = jump(ins[a])
    if j and is_hot(a) and j[1] < a and is_hot(j[1]):
        # (By the instructions the range executes: the loop of steps, not the buffer's fold,
        # which runs as often on fewer.)
        edges.append((sum(n for b, n in counts.items() if j[1] <= b <= a), a, j[1]))
if not edges:
    sys.exit(f'{name}: no hot loop found')
_, back, head = max(edges)
path, a, seen = [], head, set()
while True:
    if a in seen:
        sys.exit(f'{name}: the walk from {head:#x} came back to {a:#x}')
    seen.add(a)
    j = jump(ins[a])
    if not j:
        path.append(ins[a])
        a = succ[a]
        continue
    path.append(j[0] + ' .Lloop')
    if a == back:
        break
    a = j[1] if j[0] == 'jmp' or not is_hot(succ[a]) else succ[a]
# Load-op instructions split (the header's second paragraph).
plain_loads = ('vmovapd', 'vmovupd', 'vmovdqa', 'vmovsd', 'vmovq', 'vbroadcastsd', 'vpmovsxdq')
text, spare = [], 0
for t in path:
    m = re.match(r'^(v\w+)\s+(-?0x[0-9a-f]+\(%r\w+(?:,%r\w+,\d)?\)|\(%r\w+\)),(.*)$', t)
    if m and m.group(1) not in plain_loads:
        op, mem, rest = m.groups()
        regs = [r.strip() for r in rest.split(',')]
        width = 'ymm' if 'ymm' in rest else 'xmm'
        if regs[-1] not in regs[:-1]:
            r = regs[-1]
        else:
            r = '%%%s%d' % (width, 16 + spare % 16)
            spare += 1
        text.append('%s %s,%s' % ('vmovsd' if op.endswith('sd') else 'vmovapd', mem, r))
        text.append('%s %s,%s' % (op, r, rest))
    else:
        text.append(t)
print(f'# {name}: the loop of steps at {head:#x}..{back:#x} of {binary}, {len(path)} instructions')
print('.Lloop:')
print('\n'.join('\t' + t for t in text))
EOF
cat >"$tmp/chain.py" <<'EOF'
import re, subprocess, sys
# The longest loop-carried chain of llvm-mca's input in llvm-mca's latencies, issue unlimited.
mca, path = sys.argv[1:3]
lines = [l.strip() for l in open(path) if l.startswith('\t')]
info = subprocess.run([mca, '-mcpu=znver3', '-mattr=+avx512f,+avx512vl,+avx512dq',
                       '-iterations=1', '-instruction-info', '-resource-pressure=false', path],
                      capture_output=True, text=True, check=True).stdout
lat, on = [], False
for l in info.splitlines():
    if l.startswith('[1]    [2]    [3]'):
        on = True
    elif on:
        m = re.match(r'^\s*\d+\s+(\d+)\s+[\d.]+', l)
        if m:
            lat.append(int(m.group(1)))
        elif lat:
            break
assert len(lat) == len(lines), (len(lat), len(lines))
def regs(s):
    out = []
    for r in re.findall(r'%([a-z0-9]+)', s):
        m = re.match(r'^[xy]mm(\d+)$', r)
        if m:
            out.append('v' + m.group(1))
        elif r != 'rip':
            out.append(re.sub(r'^e(..)$', r'r\1', re.sub(r'[bdwl]$', '', r)))
    return out
def operands(s):
    ops, depth, cur = [], 0, ''
    for ch in s:
        depth += (ch == '(') - (ch == ')')
        if ch == ',' and depth == 0:
            ops.append(cur.strip())
            cur = ''
        else:
            cur += ch
    return ops + ([cur.strip()] if cur.strip() else [])
ready, slot, total = {}, {}, []
iterations = 400
for it in range(iterations):
    for i, l in enumerate(lines):
        op, _, rest = l.partition(' ')
        ops = [] if op.startswith('j') else operands(rest)
        mem = [o for o in ops if '(' in o]
        if op.startswith('j'):
            srcs, dsts = ['flags'], []
        elif op.startswith(('vtest', 'cmp', 'test')):
            srcs, dsts = sum((regs(o) for o in ops), []), ['flags']
        elif op.startswith('set'):
            srcs, dsts = ['flags'], regs(ops[0])
        else:
            srcs = sum((regs(o) for o in ops[:-1]), [])
            dsts = [] if '(' in ops[-1] else regs(ops[-1])
            if '(' in ops[-1]:
                srcs += regs(ops[-1])
            elif not op.startswith(('v', 'mov', 'lea', 'set', 'tzcnt', 'bzhi')):
                srcs += dsts  # a two-operand integer instruction reads its destination
        # Zero idioms: no source.
        if op in ('vxorpd', 'vpxor', 'xorl', 'xor', 'vpcmpeqd') and len(set(ops[:-1] if op.startswith('v') else ops)) == 1:
            srcs = []
        t = max([ready.get(r, 0.0) for r in srcs] + [0.0])
        if mem and '(' in ops[-1] and not op.startswith(('cmp', 'test')):
            slot[ops[-1]] = t  # a store: the slot holds the value from then
            continue
        if mem:
            t = max(t, slot.get(mem[0], 0.0))
        done = t + (0 if op in ('vmovapd', 'vmovdqa') and not mem else lat[i])
        for r in dsts:
            ready[r] = done
    total.append(max(ready.values()))
h = iterations // 2
print('%.1f' % ((total[-1] - total[h]) / (iterations - 1 - h)))
EOF
printf '%-13s %11s %11s %7s  %s\n' workload cycles/step throughput chain busiest
for w in "${workloads[@]}"; do
    valgrind --tool=callgrind --dump-instr=yes --compress-pos=no --compress-strings=no \
        --callgrind-out-file="$tmp/cg.$w" "$bin" run "$tmp/$w.toml" --out "$tmp/run.$w" -q \
        >/dev/null 2>"$tmp/log.$w" || { cat "$tmp/log.$w" >&2; exit 1; }
    python3 "$tmp/loop.py" "$tmp/cg.$w" "$bin" "$w" >"$out/$w.s"
    report=$("$mca" -mcpu=znver3 -mattr=+avx512f,+avx512vl,+avx512dq -iterations=300 \
        ${MCA_ARGS:-} "$out/$w.s" 2>&1)
    echo "$report" >"$out/$w.mca"
    cycles=$(echo "$report" | awk '/^Total Cycles:/ { printf "%.1f", $3 / 300 }')
    rthru=$(echo "$report" | awk '/^Block RThroughput:/ { print $3 }')
    chain=$(python3 "$tmp/chain.py" "$mca" "$out/$w.s")
    busiest=$(echo "$report" | awk '
        /^Resources:/ { res = 1; next }
        res && /^\[/ { name[$1] = $3; next }
        res && /^$/ && length(name) > 0 { res = 0 }
        /^Resource pressure per iteration:/ { getline hdr; getline vals; n = split(hdr, h); split(vals, v)
            for (i = 1; i <= n; i++) if (v[i] + 0 > best) { best = v[i] + 0; which = h[i] }
            print name[which], best; exit }')
    printf '%-13s %11s %11s %7s  %s\n' "$w" "$cycles" "$rthru" "$chain" "$busiest"
done
echo "(llvm-mca's reports and inputs: $out/<workload>.mca, .s)"
