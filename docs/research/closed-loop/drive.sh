. /work/venv/bin/activate; cd /tmp/issue13
for k in 0 1 2; do timeout 600 python run_land.py 0.1 C big $k/3 plain | tail -5; done
for k in 0 1 2; do timeout 600 python baseline2.py big $k/3 | tail -2; done
