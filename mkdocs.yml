site_name: uri
site_description: Policy learning from tutorial books via Understanding, Rehearsing and Introspecting
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  results/_src/
  gen_results.py
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
# The nav lists the pages by topic. Pages other parts add (docs/adding-a-game.md, docs/tictactoe-coverage.md,
# docs/realistic-answers.md ...) go under the heading that fits.
nav:
  - Home: index.md
  - Guide:
      - The pipeline: pipeline.md
      - Real LLMs: models.md
      - Prefect, schedules and resuming: prefect.md
      - What the prompts hold: prompts.md
      - The estimate: estimate.md
      - Realistic answers: realistic-answers.md
      - Beyond one machine: scale-out.md
  - Games:
      - Tic-Tac-Toe's coverage of the board: tictactoe-coverage.md
      - Google Research Football: football.md
      - Blackjack: blackjack.md
      - Adding a game: adding-a-game.md
  - The simulated provider:
      - Its specification: simulated-provider.md
      - The reader: reader.md
  - Results:
      - Tic-Tac-Toe: results/tictactoe.md
      - Google Research Football: results/football.md
      - Introspection: results/introspection.md
      - Benchmarks: benchmarks.md
  - Record:
      - The football study: football-study.md
      - "Introspection: the record": introspection.md
