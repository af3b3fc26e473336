# The book in four parts. Chapters are py:percent scripts (.py); the pages without code are Markdown (.md).
# book/make_notebooks.py turns only the .py chapters into notebooks.
format: jb-book
root: preface
parts:
  - caption: Foundations
    chapters:
      - file: 01_environments
      - file: 01b_rl_bridge
      - file: 01c_toy_exploration
      - file: 02_ddpg
      - file: 03_forward_model
      - file: 04_meta_critic
      - file: 05_gating
  - caption: The intrinsic-motivation landscape
    chapters:
      - file: 05b_landscape
      - file: related_work
  - caption: The paper's results
    chapters:
      - file: 07_visual_analysis
      - file: compare_agents
      - file: 08_mountaincar
      - file: 08b_mountaincar_gap
      - file: 09_lunarlander
      - file: 10_halfcheetah
      - file: 12_conclusions
  - caption: Appendices
    chapters:
      - file: 06_population
      - file: 11_scale
      - file: appendix_settings
      - file: notation
      - file: references
      - file: api
      - file: course_map
      - file: launch
