# Table of contents (Jupyter Book 1.x)
format: jb-book
root: book/intro
chapters:
  - file: book/01_nonuniform_prior
  - file: book/02_contrastive
  - file: book/03_skills
  - file: book/04_covering
  - file: book/05_boredom
  - file: book/06_progression
  - file: book/07_ablations
  - file: book/08_evaluation
  - file: book/09_continuous
  - file: book/10_reward_shaping
  - file: book/10_reward_shaping_continuous
  - file: book/11_skills_vs_options
  - file: book/11_skills_vs_options_continuous
  - file: book/appendix_antmaze_walking
  - file: book/appendix_laprep_convergence
  - file: book/appendix_stability
  - file: book/scoreboard
