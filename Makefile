# hydroarm: set-up and the main jobs. `make demo` and `make test` install what they
# need (Debian packages via scripts/system-deps.sh, Python packages into .venv).
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.hydroarm-installed
export MUJOCO_GL ?= osmesa
export PYOPENGL_PLATFORM ?= osmesa

.PHONY: setup lock demo compare reproduce crosscurrent uvms-report validate validate-later test test-ray test-rl bench lint format clean

setup: $(STAMP)

# the exact versions of requirements.lock (hashes checked), then hydroarm itself without
# touching them; `make lock` refreshes the lock from pyproject.toml's ranges
$(STAMP): pyproject.toml requirements.lock scripts/system-deps.sh
	bash scripts/system-deps.sh
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --require-hashes --no-deps -r requirements.lock
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	$(PY) -m pip check
	$(PY) -m hydroarm.native || echo "native build failed: the Python callback will be used"
	touch $(STAMP)

lock:
	bash scripts/lock.sh

demo: $(STAMP)
	$(VENV)/bin/hydroarm check
	$(VENV)/bin/hydroarm run tasks/line_disturbed.toml --controller both \
		--out videos/line_disturbed --video videos/line_disturbed.mp4

compare: $(STAMP)
	$(VENV)/bin/hydroarm compare --out videos/compare.png

reproduce: $(STAMP)
	$(VENV)/bin/hydroarm reproduce --out docs/reproduction.md

# why the MRC loses the disturbed line in a 1 m/s cross-current (docs/crosscurrent.md, a few minutes)
crosscurrent: $(STAMP)
	$(PY) -m hydroarm.reports.crosscurrent --out docs/crosscurrent.md

# the vehicle-manipulator system's schemes compared (docs/uvms_results.md, a few minutes)
uvms-report: $(STAMP)
	$(PY) -m hydroarm.reports.uvms --out docs/uvms_results.md

# the Hinsdale 2023 pool trials replayed and compared (docs/validation.md, a few minutes)
validate: $(STAMP)
	$(PY) -m hydroarm.reports.hinsdale --out docs/validation.md

# the data set's later trials, not shipped (docs/validation_later.md): DATA is its
# data/hinsdale-data-2023 folder, e.g. from a clone of hkolano/UVMS-SysID-with-EAs
validate-later: $(STAMP)
	@test -n "$(DATA)" || { echo "usage: make validate-later DATA=path/to/hinsdale-data-2023"; exit 2; }
	$(PY) -m hydroarm.reports.hinsdale_later --data "$(DATA)" --out docs/validation_later.md

test: $(STAMP)
	$(VENV)/bin/ruff check src tests bench examples
	$(PY) -m pytest -q -n 2

# the Ray executor's tests need the optional extra (a large download): not in `make test`
# optional extras on top of the lock: what the lock pins stays pinned (its versions as
# constraints, without hashes); what it lacks resolves today
CONSTRAINTS := $(VENV)/constraints.txt
$(CONSTRAINTS): requirements.lock $(STAMP)
	grep -E '^[a-z0-9].*==' requirements.lock | sed 's/ .*//' > $@

test-ray: $(STAMP) $(CONSTRAINTS)
	$(PY) -m pip install --quiet -c $(CONSTRAINTS) 'ray>=2.30'
	$(PY) -m pytest -q tests/test_sweeps.py tests/test_extending.py -k ray -rs

# a real RL client on hydroarm.gym: Stable-Baselines3's check_env and a short PPO run
# with MUJOCO_GL=osmesa, on the CPU build of torch (a large download): not in `make test`;
# torch first, so that stable-baselines3 finds it and asks for no other build
test-rl: $(STAMP) $(CONSTRAINTS)
	$(PY) -m pip install --quiet -c $(CONSTRAINTS) torch==2.13.0
	$(PY) -m pip install --quiet -c $(CONSTRAINTS) stable-baselines3
	MUJOCO_GL=osmesa $(PY) -m pytest -q tests/test_rl.py -rs

bench: $(STAMP)
	$(PY) bench/bench_plant.py
	$(PY) bench/bench_closed_loop.py
	$(PY) bench/bench_sweeps.py
	$(PY) bench/bench_render.py
	$(PY) bench/bench_uvms.py

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests bench examples
	$(VENV)/bin/ruff format --check src tests bench examples

format: $(STAMP)
	$(VENV)/bin/ruff format src tests bench examples

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache .ruff_cache
