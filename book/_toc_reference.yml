# Table of contents of a build that analyses the reference controller
# (`--config chosen=reference`): it runs no evolution or selection, so the
# book holds the chapters on the stages after selection.  book/_toc.yml is
# the full book.
format: jb-book
root: reference
chapters:
  - file: model
    sections:
      - file: reconstruction
  - file: posteval
  - file: trial
  - file: noise
  - file: dynamics
  - file: robot_tests
  - file: scalability
