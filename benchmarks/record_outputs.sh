#!/usr/bin/env bash
# record_outputs.sh FPSOM OUTDIR: record 37 user-visible outputs of an fpsom install (sweep CSV/JSON,
# lookup --raw and in metres, evaluate, ranges, export-c, storage, fit-la, path, workspace,
# magnification, train, optimize, reproduce --quick) into OUTDIR, for before/after diffs of a
# refactor:  benchmarks/record_outputs.sh OLD/.venv/bin/fpsom /tmp/a; ... NEW ... /tmp/b;
# diff -rq /tmp/a /tmp/b | grep -v sqlite   (status.txt lists every exit status; the
# refusal of `ranges` on a learned table without --search brute is expected: exit 2)
set -uo pipefail
run() { "$@"; echo "exit $? : ${*:2}" >> status.txt; }
F=$1; O=$2; mkdir -p $O; cd $O; rm -f status.txt
run $F sweep --sizes 6:10:4 --rw 10,14 --rth 12 --rA 8,12 --random 2000 --format csv -o sweep.csv
run $F sweep --n 6 --rw 12 --rth 12 --rA 12 --random 1000 --layout words --word-bits 16 --format json -o sweep_words.json
run $F build -n 8 --rw 12 --rth 14 --rA 10 -o t8.npz
run $F build -n 12 --rw 16 --rth 16 --rA 16 -o t12.npz
run $F train -n 5 --steps 3000 --seed 1 -o l5.npz > train.txt
python3 - <<'PY' > pts.csv
import random
r = random.Random(7)
for i in range(3000):
    print(",".join(str(r.randrange(-100, 70000)) for _ in range(3)))
PY
python3 - <<'PY' > mpts.csv
import random
r = random.Random(8)
for i in range(500):
    print(f"{r.uniform(-0.2,0.2):.6f},{r.uniform(-0.75,-0.35):.6f},{r.uniform(0.45,0.85):.6f}")
PY
for t in t8 t12 l5; do
  run $F lookup $t.npz pts.csv --raw --format csv -o lookup_$t.csv
  run $F lookup $t.npz mpts.csv --format csv -o lookupm_$t.csv
  run $F evaluate $t.npz --format json -o eval_$t.json
  run $F ranges $t.npz --format csv -o ranges_$t.csv
  run $F ranges $t.npz --search brute --format csv -o rangesx_$t.csv
done
run $F lookup l5.npz pts.csv --raw --search brute --format csv -o lookup_l5_brute.csv
run $F lookup t8.npz pts.csv --raw --search exact --format csv -o lookup_t8_exact.csv
run $F export-c t8.npz -o c_t8 --name t8 > export_t8.txt
run $F export-c t12.npz -o c_t12 --name t12 --layout native > export_t12.txt
run $F export-c l5.npz -o c_l5 --name l5 --search brute --layout words --word-bits 16 > export_l5.txt
run $F storage --format csv -o storage.csv
run $F fit-la --format csv -o fitla.csv
run $F path -n 10 --format csv -o path.csv
run $F workspace --format json -o ws.json
run $F magnification --dim 1 --steps 20000 --seeds 0,1 --format json -o mag.json
run $F optimize --budget 200kB --quick-model --random 2000 --format json -o opt.json
run $F reproduce -o rq --quick > /dev/null
run $F magnification --dim 3 -n 5 --steps 20000 --seeds 0 --density hotspot --format json -o mag3.json
run $F train -n 4 --mode float --steps 4000 --seed 2 -o lf4.npz --curve curve.csv > trainf.txt
run $F optimize --tolerance 2mm --quick-model --random 2000 --format json -o optt.json
run $F evaluate lf4.npz --search exact --format csv -o eval_lf4.csv
run $F path -n 6 --rw 10 --rth 10 --rA 8 --format csv -o pathq.csv
