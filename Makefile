# fivelink-drake: every target creates the virtual environment itself.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= out
STAMP := $(VENV)/.installed

.PHONY: venv demo test docs bench parity contact-parity mesh mesh-c1 mesh-c2 mesh-paper mesh-family4 mesh-family8 validate-family4 validate-family8 mesh-designed validate-designed fig9-designed how-many validate validate-c1 validate-c2 fidelity design clean

venv: $(STAMP)

# compileall: bytecode written once (with PYTHONDONTWRITEBYTECODE set, every command would compile the package, ~0.1 s);
# fast.warmup: the step map's kernels compiled once into numba's cache (~1.5 min of CPU here), so
# the first walk/mesh of a fresh install loads them in seconds (fivelink_drake/fast/warmup.py)
$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	$(BIN)/python -m compileall -q fivelink_drake
	$(BIN)/python -m fivelink_drake.fast.warmup
	touch $(STAMP)

demo: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/fivelink walk --controller 1 --steps 8 --terrain sine --log $(OUT)/walk1.json --html $(OUT)/walk1.html --plots $(OUT)/plots1
	$(BIN)/fivelink walk --controller 2 --steps 8 --terrain sine --log $(OUT)/walk2.json --html $(OUT)/walk2.html --plots $(OUT)/plots2
	rm -rf $(OUT)/mesh_ci.npz.ckpt
	$(BIN)/fivelink mesh --config ci --out $(OUT)/mesh_ci.npz --executor serial --quiet
	$(BIN)/fivelink analyze $(OUT)/mesh_ci.npz --controller 2 --mu 5 --sigma 1.5
	$(BIN)/fivelink montecarlo $(OUT)/mesh_ci.npz --controller 2 --mu 5 --sigma 1.5 --lives 200 --quiet

test: $(STAMP)
	$(BIN)/python -m pytest

# the documentation site (docs/conf.py): the Markdown pages, the notebooks executed (small sizes),
# the CLI and API references generated from the code; offline, warnings as errors; always a fresh
# build (-E), so that the notebooks' outputs and the API follow the code (~1 min on 2 cores)
docs: $(STAMP)
	$(BIN)/python -m sphinx -E -W --keep-going -b html -d $(OUT)/docs.doctrees docs $(OUT)/docs
	@echo "open $(OUT)/docs/index.html"

bench: $(STAMP)
	$(BIN)/python scripts/bench.py
	$(BIN)/python scripts/bench_sensitivity.py

parity: $(STAMP)
	$(BIN)/python scripts/parity.py --rows 500 --accuracy 1e-5

# the rigid-impact idealization against Drake's compliant contact (docs/contact.md; ~1 h on 2 busy cores, resumable)
contact-parity: $(STAMP)
	nice -n 5 $(BIN)/python scripts/contact_parity.py --rows 200 --out $(OUT)/contact_parity

mesh: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/fivelink mesh --config default --out $(OUT)/mesh.npz $(if $(wildcard $(OUT)/mesh.npz.ckpt),--resume,)

# configs/NAME.toml into out/mesh_NAME.npz, resuming if interrupted: c1 (~40 s) and c2 (~11 min)
# are scoped to one controller (its questions only); paper is the paper's recipe (does not close)
mesh-c1 mesh-c2 mesh-paper: mesh-%: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/fivelink mesh --config $* --out $(OUT)/mesh_$*.npz $(if $(wildcard $(OUT)/mesh_$*.npz.ckpt),--resume,)

# the default method over a controller set (configs/family4.toml, family8.toml: family.toml with
# a 60,000-point guided budget; configs/controllers/familyN.toml), resuming if interrupted:
# family4 10 min 19 s on 2 cores, 2.7 GB peak; family8 24 min 18 s, 6.5 GB (docs/controllers.md;
# family.toml's 200,000 points for four: 30 min 26 s). Then "how many controllers are needed" on
# the family8 mesh (HOW_MANY_MESH= another mesh of a nested set, e.g. out/mesh_family4.npz or a
# CI-sized one: fivelink mesh --config ci --controllers family4 ...): K = 1, 2, 4, 8, five
# terrains and the footstep task, chain against simulation
mesh-family4 mesh-family8: mesh-family%: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/fivelink mesh --config family$* --controllers family$* --out $(OUT)/mesh_family$*.npz \
		$(if $(wildcard $(OUT)/mesh_family$*.npz.ckpt),--resume,)

# the chain against simulation on the family4 mesh: fixed controllers and the optimal policy over
# four (~6 min on 2 cores; docs/controllers.md)
FAMILY4_CASES ?= c1:4:2,c2:4:2,c3:4:2,c1:0:3,c2:2:3,c3:2:3,c4:6:1.5,c2:5:1,optimal:6:1.5,optimal:6:2,optimal:7:1
validate-family4: $(STAMP)
	test -f $(OUT)/mesh_family4.npz || $(MAKE) mesh-family4
	$(BIN)/fivelink validate $(OUT)/mesh_family4.npz --out $(OUT)/validate_family4 --cases $(FAMILY4_CASES) \
		--budget 300000 --no-continuous

# the chain against simulation on the family8 mesh off the study's terrains (~6 min): its fixed
# controllers agree (within 8.2%); the optimal policy over eight on steeper slopes is overrated
# 3.5-7x, and its answers carry the warning that the chain is not to be trusted there
FAMILY8_CASES ?= c5:6:1.5,c8:5:1,optimal:7:1,optimal:6:2,optimal:6:1.5
validate-family8: $(STAMP)
	test -f $(OUT)/mesh_family8.npz || $(MAKE) mesh-family8
	$(BIN)/fivelink validate $(OUT)/mesh_family8.npz --out $(OUT)/validate_family8 --cases $(FAMILY8_CASES) \
		--budget 300000 --no-continuous

# the designed set (configs/controllers/designed.toml) under the physical limits (models/limits.toml):
# its mesh (configs/designed.toml: family.toml's method, probes on Table V's four terrains), the
# chain against simulation on Table V's terrains (each designed controller on its own and the
# others, the optimal policy over the set) and Fig. 9 over the set (docs/design.md), resuming if interrupted
DESIGNED = --model limits --controllers designed
DESIGNED_CASES ?= level:0:2,level:0:3,level:4:2,level:5:1,down:0:3,down:4:2,up:4:2,up:0:3,optimal:0:3,optimal:4:2
DESIGNED_BUDGET ?= 4000
mesh-designed: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/fivelink mesh --config designed $(DESIGNED) --out $(OUT)/mesh_designed.npz \
		$(if $(wildcard $(OUT)/mesh_designed.npz.ckpt),--resume,)

validate-designed: $(STAMP)
	test -f $(OUT)/mesh_designed.npz || $(MAKE) mesh-designed
	$(BIN)/fivelink validate $(OUT)/mesh_designed.npz $(DESIGNED) --out $(OUT)/validate_designed \
		--cases $(DESIGNED_CASES) --budget $(DESIGNED_BUDGET) --no-continuous

fig9-designed: $(STAMP)
	test -f $(OUT)/mesh_designed.npz || $(MAKE) mesh-designed
	$(BIN)/python scripts/fig9.py $(OUT)/mesh_designed.npz $(OUT)/fig9_designed --questions=0:3,4:2 --budget 3000

HOW_MANY_MESH ?= $(OUT)/mesh_family8.npz
how-many: $(STAMP)
	test -f $(HOW_MANY_MESH) || $(MAKE) $(patsubst $(OUT)/mesh_%.npz,mesh-%,$(HOW_MANY_MESH))
	$(BIN)/python scripts/how_many.py $(HOW_MANY_MESH) $(OUT)/how_many --lives 150 --horizon 1000 \
		--gap-widths 0.05 0.1 0.2

# ~29 min on 2 cores on the default mesh (8.0 M simulated steps in two worker processes; docs/trust.md): ±5% intervals
# on the cases up to ~2,000 steps
VALIDATE_BUDGET ?= 2200000
validate: $(STAMP)
	test -f $(OUT)/mesh.npz || $(MAKE) mesh
	$(BIN)/fivelink validate $(OUT)/mesh.npz --out $(OUT)/validate --budget $(VALIDATE_BUDGET)
	# the paper's safe set (margin 0) may see a fall (exit 1: recorded in the JSON, README); the margin-2 one must not
	-$(BIN)/fivelink safety $(OUT)/mesh.npz --simulate --lives 20 --steps 80 --json > $(OUT)/validate/safety.json
	$(BIN)/fivelink safety $(OUT)/mesh.npz --simulate --lives 20 --steps 80 --margin 2 --json > $(OUT)/validate/safety_margin2.json

# a scoped mesh on validate's cases of its controller, against the simulations validate ran
# (reused: same cases, slope columns, failure set, seed and burn-in; seconds, not half an hour)
C1_CASES ?= 1:3:2,1:0:3,1:1:2,1:-4:1.5
C2_CASES ?= 2:6:1.5,2:5:1,2:4:2,2:2:3,2:0:3
validate-c1 validate-c2: validate-c%: $(STAMP)
	test -f $(OUT)/mesh_c$*.npz || $(MAKE) mesh-c$*
	test -f $(OUT)/validate/validation.json || $(MAKE) validate
	$(BIN)/fivelink validate $(OUT)/mesh_c$*.npz --out $(OUT)/validate_c$* --cases $(C$*_CASES) --budget $(VALIDATE_BUDGET) \
		--truth $(OUT)/validate/validation.json

# the fidelity study (docs/fidelity.md): the paper's claims measured on the model variants of
# model/variants.py by full simulation (~7 min a variant on 2 cores; resumable), then the
# search over the leg COM offsets (scripts/fidelity_search.py, ~2 min a grid point)
fidelity: $(STAMP)
	$(BIN)/python scripts/fidelity.py --out $(OUT)/fidelity --lives 100 --max-steps 1000
	$(BIN)/python scripts/fidelity_search.py --out $(OUT)/fidelity_search

# configs/controllers/designed.toml (docs/design.md): `fivelink design` runs under the limits model as
# shipped, each resumable, warm-started from the previous round's designs (configs/controllers/
# design_starts.toml); up in two stages (the second from the first's best with more lives), down
# not re-searched (it settles and walks under the current engines). Then joined.
UP_GENERATIONS ?= 40
UP2_GENERATIONS ?= 25
LEVEL_GENERATIONS ?= 14
STARTS = configs/controllers/design_starts.toml
DESIGN = $(BIN)/fivelink design --model limits --executor process --workers 1
resume = $(if $(wildcard $(OUT)/design/$(1).ckpt),--resume,)
design: $(STAMP)
	mkdir -p $(OUT)/design
	$(DESIGN) --mu 4 --sigma 2 --name up --controllers $(STARTS) --start up --sigma0 0.04 \
		--generations $(UP_GENERATIONS) --remeasure-lives 1000 --remeasure-cap 1000 \
		--out $(OUT)/design/up1.toml $(call resume,up1)
	$(DESIGN) --mu 4 --sigma 2 --name up --controllers $(OUT)/design/up1.toml --start up --lives 24 --horizon 300 \
		--sigma0 0.025 --generations $(UP2_GENERATIONS) --remeasure-lives 1000 --remeasure-cap 1000 \
		--out $(OUT)/design/up.toml $(call resume,up)
	$(DESIGN) --mu 0 --sigma 2 --name level --controllers $(STARTS) --start level --lives 32 --horizon 600 \
		--sigma0 0.03 --impact-margin 0.3 --generations $(LEVEL_GENERATIONS) --remeasure-lives 300 \
		--remeasure-cap 1000 --out $(OUT)/design/level.toml $(call resume,level)
	$(BIN)/python -m fivelink_drake.analysis.design.output configs/controllers/designed.toml \
		$(OUT)/design/level.toml $(OUT)/design/up.toml $(STARTS):down

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
