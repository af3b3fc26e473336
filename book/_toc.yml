# The book in parts. Chapters are py:percent scripts (.py); the pages without code are Markdown (.md).
# book/make_notebooks.py turns only the .py chapters into notebooks.
# The appendices are lettered in the sidebar (the `title` of each entry), so that it reads 1 ... 12, A ... H;
# chapters 6 and 11 keep their numbers inside their pages, which the other chapters cite.
format: jb-book
root: preface
parts:
  - caption: Foundations
    chapters:
      - file: 01_environments
      - file: 01a_bandits
      - file: 01b_rl_bridge
      - file: 01c_toy_exploration
      - file: 02_ddpg
      - file: 03_forward_model
      - file: 04_meta_critic
      - file: 05_gating
  - caption: The intrinsic-motivation landscape
    chapters:
      - file: 05b_landscape
      - file: 05c_rnd_icm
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
      - file: findings
  - caption: Appendices
    chapters:
      - file: course_map
        title: "A. Course map"
      - file: launch
        title: "B. Running the chapters"
      - file: notation
        title: "C. Notation"
      - file: appendix_settings
        title: "D. Settings and deviations"
      - file: 06_population
        title: "E. Training many agents at once (chapter 6)"
      - file: 11_scale
        title: "F. Replicating at scale (chapter 11)"
      - file: api
        title: "G. API reference"
      - file: references
        title: "H. References"
      - file: report_to_authors
        title: "I. A report to the authors"
