# Table of contents.  Every file listed here that is a MyST notebook (jupytext
# front matter) is executed by the workflow before the book is built; see
# the chapter "Extending" for how to add one.
format: jb-book
root: overview
chapters:
  - file: scorecard
  - file: model
    sections:
      - file: reconstruction
  - file: evolution
  - file: selection
  - file: posteval
  - file: roles
  - file: trial
  - file: noise
  - file: sensitivity
  - file: dynamics
  - file: robot_tests
  - file: scalability
    sections:
      - file: swarm
  - file: performance
  - file: extending
