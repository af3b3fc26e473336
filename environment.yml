# Conda environment for Binder (and for anyone who prefers conda to `make`).
# Everything but Python comes from pip, pinned in requirements.txt. torch is pinned there to
# torch==2.13.0, the CPU build used by the project; the book and the library run on the CPU only.
# (Where pip would pick a CUDA wheel instead, add
#  --extra-index-url https://download.pytorch.org/whl/cpu before the -r line.)
name: minimm
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r requirements.txt
      - -e .
