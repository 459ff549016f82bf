# mecanum-hil: two commands do everything.
#   make demo   set up, build, run an emulated HIL session (rect, AVR under simavr)
#   make test   set up, build, run the tests (all but those marked slow; make test-all runs every one)
SHELL := /bin/bash
ROOT  := $(CURDIR)
BUILD := $(ROOT)/build
PY    := $(ROOT)/.venv/bin/python
DEMO_ARGS ?= --profile paper --target sim --scenario rect --controller ah2 --uncertainty 0.2 --variation const
# the first 120 s of the rect (a first summary within about a minute); make demo-full runs all 544 s
DEMO_DURATION ?= --duration 120
PYTEST_ARGS ?=

.PHONY: all setup build firmware bridge vboard dialect kernels demo demo-full test test-all test-slow mutate bench clean golden help

all: build

help:
	@echo "make demo   - set up, build, run an emulated HIL session (the first 120 s of rect) and record it"
	@echo "make demo-full - the same for the whole 544 s trajectory"
	@echo "make test   - set up, build, run the tests but those marked slow (make test-all runs those too)"
	@echo "make test-all - the same with the tests marked slow (the long end-to-end runs)"
	@echo "make test-slow - only the tests marked slow (CI runs them after make test)"
	@echo "make mutate - mutation testing of the verdict code (MUTATE=hil/session/verdict.py for one module)"
	@echo "make bench  - set up, build, print the benchmark table"
	@echo "make golden - regenerate the golden recordings in recordings/golden"

setup:
	@tools/setup.sh

build: setup firmware bridge vboard dialect kernels

# numba's compiled simulator kernels (cached in the checkout): compiled here once, not in a first hil sim or campaign
kernels: setup
	@$(PY) -c "from plant.batch import warm_kernel; from plant.robot_plant import warm_kernel as robot; \
	  print(f'simulator kernels ready in {warm_kernel() + robot():.1f} s (numba cache)')"

firmware: setup
	@$(MAKE) --no-print-directory -C firmware BUILD=$(BUILD) PYTHON=$(PY) avr host robot sizes bench-avr

bridge: setup
	@$(MAKE) --no-print-directory -C tools/simavr_bridge BUILD=$(BUILD)

vboard: setup
	@$(MAKE) --no-print-directory -C tools/virtual_mega BUILD=$(BUILD)

dialect: setup
	@$(PY) -m hil.dialect --generate --install >/dev/null

demo: build
	@mkdir -p recordings
	$(PY) -m hil run $(DEMO_ARGS) $(DEMO_DURATION) --record recordings/demo-rect.mcap --overwrite
	@echo "demo: the first 120 s of the rect trajectory; 'make demo-full' runs all 544 s (about a minute more)"

demo-full: build
	@mkdir -p recordings
	$(PY) -m hil run $(DEMO_ARGS) --record recordings/demo-rect-full.mcap --overwrite

test: build
	$(PY) -m pytest -m "not slow" $(PYTEST_ARGS)

test-all: build
	$(PY) -m pytest $(PYTEST_ARGS)

# only the tests marked slow (CI runs them after make test: the fuzz run, the flashes, the campaign throughput)
test-slow: build
	$(PY) -m pytest -m slow $(PYTEST_ARGS)

MUTATE ?=
mutate: build
	@$(PY) -c "import cosmic_ray" 2>/dev/null || $(PY) -m pip install -q -e ".[test,farm,mutate]"
	$(PY) tools/mutate.py $(MUTATE)

bench: build
	$(PY) -m hil bench

golden: build
	$(PY) -m hil golden --out recordings/golden

clean:
	rm -rf $(BUILD)
