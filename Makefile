# atbmw: the paper pipeline with real file dependencies, plus set-up, tests and benchmarks.
# Every target bootstraps .venv from python3 when it is missing.
PYTHON ?= python3
# Two cores: independent stages run side by side; output stays grouped per target.
MAKEFLAGS += --jobs=2 --output-sync=target
VENV   := .venv
PY     := $(VENV)/bin/python
ATBMW  := $(VENV)/bin/atbmw
STAMP  := $(VENV)/.stamp

PAPER   := build/paper
DATA    := datasets/paper
SYN     := datasets/synthetic
MODELS  := $(sort $(wildcard $(DATA)/models/*.yaml))
NAMES   := $(notdir $(basename $(MODELS)))
CONFIGS := $(sort $(wildcard $(DATA)/configs/*.yaml))
PUB     := $(DATA)/published.yaml
PNEU    := configs/pneumatic_cylinder.yaml configs/pneumatic_design.yaml

DATASETS   := $(NAMES:%=$(SYN)/%.stamp)
IDENTIFIED := $(NAMES:%=$(PAPER)/identified/%.yaml)
T_IDENT    := $(PAPER)/table_I_identified.csv
T_DESIGN   := $(PAPER)/table_II.csv
T_ROBUST   := $(PAPER)/robustness_table_II.csv
T_TUNE     := $(PAPER)/table_III.csv
T_SIM      := $(PAPER)/table_IV.csv
T_SPEC     := $(PAPER)/table_spec_design.csv
# the wind-tunnel experiments (Tables VII, VIII; Case 2 figures 10-13)
WIND_SPEC  := configs/wind_tunnel.yaml
T_WIND     := $(PAPER)/table_VII.csv $(PAPER)/table_VIII.csv
WIND_FIGS  := $(addprefix $(PAPER)/wind_tunnel/,fig10_case2_load.png fig11_case2_test_A.png \
                fig12_case2_test_B.png fig13_case2_test_C.png)
T_SWEEP    := $(PAPER)/table_sweep.csv
REPORT     := $(PAPER)/report/report.html
INDEX      := $(PAPER)/index.html
CHECK      := $(PAPER)/check.txt

.PHONY: help venv test test-slow test-slow-only test-realistic paper datasets identify design tune simulate wind-tunnel sweep report schema docs bench fuzz clean

help:
	@echo "make venv       the set-up alone: .venv with atbmw installed, its first kernels compiled"
	@echo "make paper      the whole pipeline into $(PAPER)/, ending with 'atbmw paper --check'"
	@echo "make test       the test suite within its time budget (docs/testing.md)"
	@echo "make test-slow-only  the slow checks alone (CI's last step); make test-slow: everything"
	@echo "make test-realistic  design by targets on the 24 realistic actuators alone (slow; part of test-slow-only)"
	@echo "make datasets   synthetic PRBS/chirp logs of every Table I model ($(SYN)/)"
	@echo "make identify   Table I identified back from those logs ($(PAPER)/identified/)"
	@echo "make design     Tables II and V from the printed and the identified models"
	@echo "make tune       Tables III and VI (PIDF tuned to a 60 deg phase margin)"
	@echo "make simulate   Groups 1 and 2 for every actuator and controller, the pneumatic case"
	@echo "make wind-tunnel  Tables VII and VIII, the Case 2 figures (the wind-tunnel scenario)"
	@echo "make sweep      table_sweep: B's Table II design over ±20 % of its parameters (Dask)"
	@echo "make report     $(PAPER)/report/report.html and $(PAPER)/index.html"
	@echo "make schema     JSON Schemas of the specs into configs/schemas/"
	@echo "make docs       the documentation site into build/site/ (mkdocs build --strict)"
	@echo "make bench      every benchmark (each prints its ratio to a baseline)"
	@echo "make fuzz       a long hypothesis campaign (ATBMW_FUZZ_EXAMPLES=20000)"
	@echo "make clean      remove build/, the synthetic logs and .venv/"

# --- set-up: the stamp depends on pyproject.toml, so a dependency change reinstalls.
$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	@# fmu: the FMU export's FMI headers and FMPy, so that make test runs the FMU tests.
	$(PY) -m pip install --quiet -e ".[test,docs,fmu]"
	@# Byte code, as pip writes it for an installed wheel: with PYTHONDONTWRITEBYTECODE set, an
	@# editable install would compile the package from source in every run (0.15-0.2 s each).
	$(PY) -m compileall -q atbmw_tool
	@# Compile the numba kernels of make paper and the README's commands into their cache now
	@# (20-30 s), so that neither pays for it; the others compile on first use and are cached.
	$(PY) -m atbmw_tool.simulation.warm
	@touch $@

venv: $(STAMP)

# On both cores, one test file per worker at a time (module fixtures are built once); the slow
# suite stays in one process (it times thread counts and runs make itself).
test: $(STAMP)
	@# The kernels the set-up leaves to their first use (friction, its batch, the continuous
	@# loop, the replay) are compiled beside the workers' start and collection, once per cache
	@# (15-25 s the first time, 1 s after), so that no test pays for a compilation.
	@$(PY) -m atbmw_tool.simulation.warm later & warm=$$!; \
	  $(PY) -m pytest -n 2 --dist loadfile; status=$$?; \
	  wait $$warm || { echo "the kernels' warm-up failed"; exit 1; }; exit $$status

test-slow: $(STAMP)
	$(PY) -m pytest -m "slow or not slow"

# The checks marked slow, alone: .ci/run's step after `make test` and `make paper`.
test-slow-only: $(STAMP)
	$(PY) -m pytest -m slow

test-realistic: $(STAMP)
	$(PY) -m pytest -m slow tests/test_realistic_targets.py

# --- the paper pipeline. Stages exchange files; `make` reruns only what changed.
datasets: $(DATASETS)
# One process writes every model's logs (each log depends on its own model and name only):
# ten processes paid ten times for the imports, 1.3 s of CPU each.
$(DATASETS) &: $(MODELS) | $(STAMP)
	$(ATBMW) datasets generate $(NAMES:%=--model %) -o $(SYN)
	@touch $(DATASETS)

identify: $(IDENTIFIED) $(T_IDENT)
# Each model is identified as `atbmw identify LOG --validation VLOG --quiet -o SPEC` would,
# Category I and Category II models in one process each (a process per model paid ten times
# for scipy's imports, 1.2 s of CPU each), and only those whose spec is missing or older
# than their logs: $(call stale,NAMES) lists them when the recipe runs.
stale = $(foreach n,$($(1)),$(if $(shell test $(PAPER)/identified/$(n).yaml -nt $(SYN)/$(n).stamp \
          && echo fresh),,$(SYN)/$(n)_prbs_40dB_estimation.parquet))
NAMES_I  := $(filter %_catI,$(NAMES))
NAMES_II := $(filter %_catII,$(NAMES))
$(NAMES_I:%=$(PAPER)/identified/%.yaml) &: $(DATASETS) | $(STAMP)
	@mkdir -p $(PAPER)/identified
	$(PY) -m atbmw_tool.paper.identify_logs $(PAPER)/identified $(call stale,NAMES_I)
$(NAMES_II:%=$(PAPER)/identified/%.yaml) &: $(DATASETS) | $(STAMP)
	@mkdir -p $(PAPER)/identified
	$(PY) -m atbmw_tool.paper.identify_logs $(PAPER)/identified $(call stale,NAMES_II)

# The identified models, compared with the printed ones and redesigned into Tables II and V.
$(PAPER)/table_I_identified.csv $(PAPER)/table_II_identified.csv $(PAPER)/table_V_identified.csv &: \
    $(IDENTIFIED) $(CONFIGS) $(PUB) | $(STAMP)
	$(ATBMW) paper --stage identify -o $(PAPER) > /dev/null

design: $(T_DESIGN) $(T_ROBUST) $(T_IDENT) $(T_SPEC)
$(PAPER)/table_II.csv $(PAPER)/table_V.csv &: $(MODELS) $(CONFIGS) $(PUB) | $(STAMP)
	$(ATBMW) paper --stage design -o $(PAPER) > /dev/null
$(T_ROBUST): $(T_DESIGN) | $(STAMP)
	$(ATBMW) paper --stage robustness -o $(PAPER) > /dev/null

tune: $(T_TUNE)
$(PAPER)/table_III.csv $(PAPER)/table_VI.csv &: $(MODELS) $(PUB) | $(STAMP)
	$(ATBMW) paper --stage pid -o $(PAPER) > /dev/null

simulate: $(T_SIM)
$(PAPER)/table_IV.csv $(PAPER)/pneumatic_case.csv &: $(T_DESIGN) $(T_TUNE) $(PNEU) | $(STAMP)
	$(ATBMW) paper --stage simulate -o $(PAPER) > /dev/null

# Design by targets: from Cat I alone, gated on NRTE against the paper's weights.
$(T_SPEC): $(MODELS) $(CONFIGS) $(PUB) | $(STAMP)
	$(ATBMW) paper --stage spec_design -o $(PAPER) > /dev/null

# Case 1 runs for Tables VII and VIII, Case 2 runs of B for the figures.
wind-tunnel: $(T_WIND) $(WIND_FIGS)
$(T_WIND) &: $(T_DESIGN) $(MODELS) $(PUB) $(WIND_SPEC) | $(STAMP)
	$(ATBMW) paper --stage wind-tunnel -o $(PAPER) > /dev/null
# The report draws the Case 2 figures (on shared y-limits, in its colours); they are copied here.
$(WIND_FIGS) &: $(REPORT)
	@mkdir -p $(PAPER)/wind_tunnel
	cp $(addprefix $(PAPER)/report/figures/,$(notdir $(WIND_FIGS))) $(PAPER)/wind_tunnel/

# a sweep of B's Table II design over ±20 % of its Category I parameters.
sweep: $(T_SWEEP)
$(T_SWEEP): $(T_DESIGN) | $(STAMP)
	$(ATBMW) paper --stage sweep -o $(PAPER) > /dev/null

# The report: every actuator's runs (Table IV's four controllers on Categories I and II) and the
# pneumatic case, each controller's loop on its actuator's Category II plant, judged against
# Table IV's gate; then the wind tunnel (Tables VII, VIII, Figs. 10-13) and the sweep.
ACTS        := B L M N O
REPORT_RUNS  = $(sort $(wildcard $(ACTS:%=$(PAPER)/runs/%_*.parquet))) \
               $(sort $(wildcard $(PAPER)/runs/pneumatic_*.parquet))
REPORT_CTRLS = $(foreach a,$(ACTS),$(foreach c,uie_lqg_table_ii lqg_k_d_0_table_ii pid_paper_table_iii \
                 pid_atbmw_table_iii,-c $(PAPER)/controllers/$(c)_$(a).yaml))
report: $(INDEX)
$(REPORT): $(T_SIM) $(T_WIND) $(T_SWEEP) | $(STAMP)
	$(ATBMW) report $(REPORT_RUNS) $(REPORT_CTRLS) $(ACTS:%=--plant $(DATA)/models/%_catII.yaml) \
	  --spec 'nrte<=6' --wind-tunnel $(PAPER) --sweep $(PAPER)/sweep_table_II_B \
	  --title "atbmw: the paper's simulations, actuators B, L, M, N, O and the pneumatic cylinder" \
	  -o $(PAPER)/report
$(INDEX): $(REPORT) $(T_DESIGN) $(T_ROBUST) $(T_TUNE) $(T_IDENT) $(T_SPEC) $(T_WIND) $(WIND_FIGS) | $(STAMP)
	$(PY) -c "from atbmw_tool.reports.build import report_index; report_index('$(PAPER)')"

# The gate: every table regenerated above, against the published values.
$(CHECK): $(INDEX) $(T_SIM) $(T_DESIGN) $(T_ROBUST) $(T_TUNE) $(T_IDENT) $(T_SPEC) $(T_WIND) $(T_SWEEP) | $(STAMP)
	$(ATBMW) paper --check --reuse -o $(PAPER) > $@.tmp || (cat $@.tmp; rm -f $@.tmp; exit 1)
	@mv $@.tmp $@
	@cat $@
	@echo "paper tables and figures: $(PAPER)/index.html (tables: $(PAPER)/*.md, report: $(REPORT))"

# No recipe of its own, so `make -q paper` answers 0 once everything is up to date.
paper: $(CHECK)

schema: $(STAMP)
	$(ATBMW) schema -o configs/schemas

# The site: guides in docs/, the API, command and spec pages generated at build time.
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict --site-dir build/site
	@echo "documentation: build/site/index.html"

bench: $(STAMP)
	@status=0; for b in benchmarks/bench_*.py; do echo "== $$b"; $(PY) $$b || status=1; done; exit $$status

fuzz: $(STAMP)
	ATBMW_FUZZ_EXAMPLES=20000 $(PY) -m pytest tests/test_fuzz_loaders.py tests/test_expressions.py \
	  tests/test_lti_against_libraries.py -q

clean:
	rm -rf build $(VENV) $(SYN)/*.parquet $(SYN)/*.stamp
