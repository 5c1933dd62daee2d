# footplan — the two commands a new user needs: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= out

.PHONY: demo test test-quick lint bench bench-sim bench-replan bench-batch clean

$(BIN)/activate:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: $(BIN)/activate pyproject.toml
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-fast: $(BIN)/activate pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[fast]'
	touch $(VENV)/.installed $@

$(VENV)/.installed-dev: $(BIN)/activate pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[dev,viz,sim,batch]'
	touch $(VENV)/.installed $@

demo: $(VENV)/.installed
	$(BIN)/footplan plan --out $(OUT)
	MPLBACKEND=Agg $(BIN)/footplan plot $(OUT) --out $(OUT)/figures
	@if $(BIN)/python -m pip install --quiet -e '.[sim]'; then \
		MPLBACKEND=Agg $(BIN)/footplan simulate $(OUT) --out $(OUT) --video \
		|| echo "demo: the simulation did not run (see the message above); going on"; \
	else echo "demo: the sim extra (mujoco, imageio) cannot be installed: no simulation"; fi
	MPLBACKEND=Agg $(BIN)/footplan report $(OUT) --out $(OUT)

test: $(VENV)/.installed-dev
	$(BIN)/ruff check src tests benchmarks examples
	$(BIN)/ruff format --check src tests benchmarks examples
	$(BIN)/mypy
	$(BIN)/python -m pytest -q

test-quick: $(VENV)/.installed-dev
	$(BIN)/python -m pytest -q -m "not slow"

bench: $(VENV)/.installed-fast
	FOOTPLAN_NUMBA=1 $(BIN)/python benchmarks/bench_plan.py

bench-sim: $(VENV)/.installed-dev
	MPLBACKEND=Agg $(BIN)/python benchmarks/bench_sim.py

bench-replan: $(VENV)/.installed-fast
	FOOTPLAN_NUMBA=1 $(BIN)/python benchmarks/bench_replan.py

bench-batch: $(VENV)/.installed-dev
	FOOTPLAN_NUMBA=1 $(BIN)/python benchmarks/bench_batch.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .mypy_cache .ruff_cache .hypothesis
