. /work/venv/bin/activate; cd /tmp/issue13
for k in 0 1 2 3; do timeout 600 python run_robust.py big $k/4 > robust_big_$k.log 2>&1; tail -2 robust_big_$k.log; done
