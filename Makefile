# fivelink-drake: every target creates the virtual environment itself.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= out
STAMP := $(VENV)/.installed

.PHONY: venv demo test bench parity mesh mesh-c1 mesh-c2 mesh-paper validate validate-c1 validate-c2 clean

venv: $(STAMP)

# compileall: bytecode written once (with PYTHONDONTWRITEBYTECODE set, every command would compile the package, ~0.1 s)
$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	$(BIN)/python -m compileall -q fivelink_drake
	touch $(STAMP)

demo: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/fivelink walk --controller 1 --steps 8 --terrain sine --json $(OUT)/walk1.json --html $(OUT)/walk1.html --plots $(OUT)/plots1
	$(BIN)/fivelink walk --controller 2 --steps 8 --terrain sine --json $(OUT)/walk2.json --html $(OUT)/walk2.html --plots $(OUT)/plots2
	rm -rf $(OUT)/mesh_ci.npz.ckpt
	$(BIN)/fivelink mesh --config ci --out $(OUT)/mesh_ci.npz --executor serial --quiet
	$(BIN)/fivelink analyze $(OUT)/mesh_ci.npz --controller 2 --mu 5 --sigma 1.5
	$(BIN)/fivelink montecarlo --discrete $(OUT)/mesh_ci.npz --controller 2 --mu 5 --sigma 1.5 --lives 200 --quiet

test: $(STAMP)
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python scripts/bench.py

parity: $(STAMP)
	$(BIN)/python scripts/parity.py --rows 500 --accuracy 1e-5

mesh: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/fivelink mesh --config default --out $(OUT)/mesh.npz $(if $(wildcard $(OUT)/mesh.npz.ckpt),--resume,)

# the scoped controller-2 mesh (configs/c2.toml, ~11 min on 2 cores): controller-2 questions only
mesh-c2: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/fivelink mesh --config c2 --out $(OUT)/mesh_c2.npz $(if $(wildcard $(OUT)/mesh_c2.npz.ckpt),--resume,)

# the scoped controller-1 mesh (configs/c1.toml, ~20 s): controller-1 questions only
mesh-c1: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/fivelink mesh --config c1 --out $(OUT)/mesh_c1.npz $(if $(wildcard $(OUT)/mesh_c1.npz.ckpt),--resume,)

mesh-paper: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/fivelink mesh --config paper --out $(OUT)/mesh_paper.npz $(if $(wildcard $(OUT)/mesh_paper.npz.ckpt),--resume,)

# ~32 min on 2 cores on the default mesh: ±5% intervals on the cases up to ~2,000 steps
VALIDATE_BUDGET ?= 2200000
validate: $(STAMP)
	test -f $(OUT)/mesh.npz || $(MAKE) mesh
	$(BIN)/fivelink validate $(OUT)/mesh.npz --out $(OUT)/validate --budget $(VALIDATE_BUDGET)
	# the paper's safe set (margin 0) may see a fall (exit 1: recorded in the JSON, README); the margin-2 one must not
	-$(BIN)/fivelink safety $(OUT)/mesh.npz --simulate --lives 20 --steps 80 --json > $(OUT)/validate/safety.json
	$(BIN)/fivelink safety $(OUT)/mesh.npz --simulate --lives 20 --steps 80 --margin 2 --json > $(OUT)/validate/safety_margin2.json

# the scoped controller-2 mesh on validate's controller-2 cases, against the simulations validate
# ran (reused: same cases, slope columns, failure set, seed and burn-in; minutes, not an hour)
C1_CASES ?= 1:3:2,1:0:3,1:1:2,1:-4:1.5
validate-c1: $(STAMP)
	test -f $(OUT)/mesh_c1.npz || $(MAKE) mesh-c1
	test -f $(OUT)/validate/validation.json || $(MAKE) validate
	$(BIN)/fivelink validate $(OUT)/mesh_c1.npz --out $(OUT)/validate_c1 --cases $(C1_CASES) --budget $(VALIDATE_BUDGET) \
		--truth $(OUT)/validate/validation.json

C2_CASES ?= 2:6:1.5,2:5:1,2:4:2,2:2:3,2:0:3
validate-c2: $(STAMP)
	test -f $(OUT)/mesh_c2.npz || $(MAKE) mesh-c2
	test -f $(OUT)/validate/validation.json || $(MAKE) validate
	$(BIN)/fivelink validate $(OUT)/mesh_c2.npz --out $(OUT)/validate_c2 --cases $(C2_CASES) --budget $(VALIDATE_BUDGET) \
		--truth $(OUT)/validate/validation.json

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
