# The book in parts. Chapters are py:percent scripts (.py); the pages without code are Markdown (.md).
# book/make_notebooks.py turns only the .py chapters into notebooks.
# The chapters are numbered 1 ... 19 in reading order, their files named by their number; the appendices
# are lettered A ... I (the `title` of each entry, and the headings of appendices E, F and I).
# tests/test_numbering.py checks that every reference of the prose to a chapter, a section or an appendix
# resolves against this table.
format: jb-book
root: preface
parts:
  - caption: Foundations
    chapters:
      - file: 01_environments
      - file: 02_bandits
      - file: 03_rl_bridge
      - file: 04_toy_exploration
      - file: 05_ddpg
      - file: 06_forward_model
      - file: 07_meta_critic
      - file: 08_gating
  - caption: The intrinsic-motivation landscape
    chapters:
      - file: 09_landscape
      - file: 10_rnd_icm
      - file: 11_related_work
  - caption: The paper's results
    chapters:
      - file: 12_visual_analysis
      - file: 13_compare_agents
      - file: 14_mountaincar
      - file: 15_mountaincar_gap
      - file: 16_lunarlander
      - file: 17_halfcheetah
      - file: 18_conclusions
      - file: 19_findings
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
      - file: appendix_e_population
        title: "E. Training many agents at once"
      - file: appendix_f_scale
        title: "F. Replicating at scale"
      - file: api
        title: "G. API reference"
      - file: references
        title: "H. References"
      - file: report_to_authors
        title: "I. A report to the authors"
