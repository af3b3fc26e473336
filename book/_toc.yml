format: jb-book
root: preface
chapters:
  - file: 01_environments
  - file: 02_ddpg
  - file: 03_forward_model
  - file: 04_meta_critic
  - file: 05_gating
  - file: 06_population
