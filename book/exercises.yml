# The declared difficulty of every exercise, from which book/make_student.py computes its points
# (POINTS.md gives the table and the reasoning), and, for an exercise that asks to re-implement a
# library function, the names of the library the answer must not call (book/grade.py checks the answer
# cell's syntax tree for them). Projects are worth 10 points whatever their difficulty (the rubric of
# course_map.md); they are listed as "project".
#
#   easy:   one formula or a few lines that the chapter's text spells out        (check: 1 point)
#   medium: a computation the text describes but does not write out              (check: 2 points)
#   hard:   a derivation, a controller or a transcription the student must build (check: 3 points)
#   and a written answer beside a check earns 1 point more, graded by hand.
01_environments:
  1: easy
  2: medium
  3: easy
  4: hard
02_bandits:
  1: easy
  2: easy
  3: medium
  4: project
03_rl_bridge:
  1: medium
  2: easy
  3: easy
  4: medium
04_toy_exploration:
  1: easy
  2: easy
  3: medium
  4: project
05_ddpg:
  1: easy
  2: easy
  3: medium
  4: hard
  5: project
06_forward_model:
  1: easy
  2: medium
  3: medium
07_meta_critic:
  1: medium
  2: medium
  3: medium
  4: hard
08_gating:
  1: easy
  2: medium
  3: medium
  4: project
  5: project
09_landscape:
  1: medium
  2: hard
  3: project
10_rnd_icm:
  1: project
appendix_e_population:
  1: medium
  2: medium
  3: easy
12_visual_analysis:
  1: medium
  2: medium
  3: easy
  4: project
14_mountaincar:
  1: medium
  2: medium
  3: hard
15_mountaincar_gap:
  1: easy
16_lunarlander:
  1: {difficulty: hard, reimplements: [permutation_test]}
  2: medium
  3: easy
17_halfcheetah:
  1: medium
  2: medium
appendix_f_scale:
  1: easy
  2: easy
  3: medium
  4: medium
  5: easy
18_conclusions:
  1: {difficulty: medium, reimplements: [holm]}
  2: medium
  3: hard
19_findings:
  1: medium
report_to_authors:
  1: medium
