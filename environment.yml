# Conda environment for Binder (and for anyone who prefers conda to `make`).
# Everything but Python comes from pip, pinned in requirements.txt (torch==2.13.0 there: the CPU
# build the project uses; the book and the library run on the CPU only).
name: minimm
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r requirements.txt
      - -e .
