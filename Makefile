# make book   create .venv if needed, then execute every chapter and build the HTML book
# make test   create .venv if needed, then run every test
# make student  the student edition in build/student: notebooks and HTML without solutions, quiz answers,
#               hidden tests or check outputs, with each exercise's points (POINTS.md)
# make grade CHAPTER=18_conclusions SUBMISSION=path.ipynb   a student's notebook of that chapter, graded
# make bench  throughput benchmark against stable-baselines3 (installs requirements-bench.txt)
# make clean  remove build outputs, caches and the quick-start runs (make distclean: .venv too)

PYTHON_BOOTSTRAP := $(shell command -v python3.11 2>/dev/null || command -v python3)
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
BENCH_STAMP := $(VENV)/.installed-bench

# The chapters' notebooks, generated from their py:percent sources for nbval (never committed).
NOTEBOOKS := build/notebooks
EXECUTED  := build/executed
STUDENT   := build/student
NBVAL_FLAGS := --nbval-current-env --nbval-cell-timeout=900 --nbval-sanitize-with book/sanitize.cfg

TEST_ENV := MINIMM_FAST=1 OMP_NUM_THREADS=1

.PHONY: all test book student grade bench clean distclean venv
all: test

venv: $(STAMP)

# (Re)install when .venv is missing or requirements.txt / pyproject.toml changed since the last install.
$(STAMP): requirements.txt pyproject.toml
	@test -x $(PY) || { echo "creating $(VENV) with $(PYTHON_BOOTSTRAP)"; $(PYTHON_BOOTSTRAP) -m venv $(VENV); }
	$(PY) -m pip install -r requirements.txt
	$(PY) -m pip install -e .
	@touch $@

$(BENCH_STAMP): requirements-bench.txt $(STAMP)
	$(PY) -m pip install -r requirements-bench.txt
	@touch $@

# Lint and types of the library; every chapter executed top to bottom under nbval in fast mode and kept
# with its outputs in $(EXECUTED); then the library's tests, and beside them the tests of the HTML build
# (marked book_build) on one build of the executed book: no warnings, no remote scripts, the bundled
# MathJax, the API page. The tests and nbval run on two worker processes (a test file, or a chapter's
# cells, stay on one); the HTML build, on one core, runs beside them, its output printed after theirs.
HTML_TESTS := build/html-tests
test: $(STAMP)
	$(PY) -m ruff check minimm tests benchmarks tools
	$(PY) -m ruff format --check minimm tests benchmarks tools
	$(PY) -m mypy
	rm -rf $(NOTEBOOKS) $(EXECUTED) $(HTML_TESTS) && $(PY) book/make_notebooks.py $(NOTEBOOKS) && mkdir -p $(HTML_TESTS)
	$(TEST_ENV) PYTHONPATH=book $(PY) -m pytest --nbval $(NOTEBOOKS) -n 2 --dist loadscope --durations=10 $(NBVAL_FLAGS) -p no:cacheprovider \
		-p nbval_executed --executed-to $(EXECUTED) -p nbval_longest_first
	MINIMM_EXECUTED=$(EXECUTED) $(PY) -m pytest tests/test_course.py -m book_build -p no:cacheprovider \
		--basetemp $(HTML_TESTS)/tmp > $(HTML_TESTS)/log 2>&1 & html=$$!; \
	$(TEST_ENV) $(PY) -m pytest tests -n 2 --dist loadfile --durations=10 -m "not book_build"; unit=$$?; \
	wait $$html; built=$$?; echo "--- the HTML build's tests ($(HTML_TESTS)/log):"; cat $(HTML_TESTS)/log; \
	test $$unit -eq 0 && test $$built -eq 0

# Execute every chapter with the budgets it states and build the HTML book offline into
# book/_build/html; Sphinx warnings are errors. Execution is cached on the sources.
book: $(STAMP)
	OMP_NUM_THREADS=1 $(VENV)/bin/jupyter-book build book --builder html -W --keep-going

# The exercise convention (points, stub, hidden solution, check, hidden tests, quiz) is in book/make_student.py's
# docstring. The HTML keeps the demo outputs of the last `make book` (book/_build/jupyter_execute) if there is one.
student: $(STAMP)
	rm -rf $(STUDENT) && $(PY) book/make_student.py $(STUDENT)

# The instructor's checks (hidden tests included) put back into a student's notebook, run in fast mode,
# the points of each exercise printed (book/grade.py).
grade: $(STAMP)
	@test -n "$(CHAPTER)" -a -n "$(SUBMISSION)" || { echo "usage: make grade CHAPTER=18_conclusions SUBMISSION=path.ipynb"; exit 2; }
	$(PY) book/grade.py book/$(CHAPTER).py $(SUBMISSION)

bench: $(BENCH_STAMP)
	$(PY) benchmarks/throughput.py $(BENCH_ARGS)

clean:
	rm -rf runs/quickstart book/_build build .pytest_cache .hypothesis .mypy_cache .ruff_cache
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV)
