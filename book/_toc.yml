format: jb-book
root: preface
chapters:
  - file: 01_environments
  - file: 02_ddpg
  - file: 03_forward_model
  - file: 04_meta_critic
  - file: 05_gating
  - file: 06_population
  - file: 07_visual_analysis
  - file: 08_mountaincar
  - file: 09_lunarlander
  - file: 10_halfcheetah
  - file: 11_scale
  - file: 12_conclusions
