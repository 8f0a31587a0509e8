# Deployments of every uri flow for a process work pool. From the repository root:
#   prefect work-pool create uri-process --type process
#   prefect deploy --all --prefect-file deployments/prefect.yaml
#   prefect worker start --pool uri-process
# `uri serve` serves these same deployments from one process, without a pool or worker.
# No pull step: `prefect deploy` records the directory it runs in (the repository root) as the
# working directory of each run, where the entrypoints below resolve.
name: uri
prefect-version: 3.9.4

definitions:
  parameters: &params
    domain: tictactoe
    preset: demo
    model: null
    workspace: null
  work_pool: &pool
    name: uri-process
    work_queue_name: default

deployments:
  - name: uri-pipeline
    description: "The whole job: understand, rehearse, introspect, evaluate."
    entrypoint: flows/pipeline.py:pipeline_flow
    tags: [uri, pipeline]
    parameters: *params
    work_pool: *pool

  - name: uri-pipeline-nightly
    description: "The whole job every night at 03:00 UTC; finished tasks are cache hits, so a re-run resumes."
    entrypoint: flows/pipeline.py:pipeline_flow
    tags: [uri, pipeline, scheduled]
    parameters: *params
    schedules:
      - cron: "0 3 * * *"
        timezone: UTC
    work_pool: *pool

  - name: uri-understand
    description: "Extract knowledge from the book and aggregate it round by round."
    entrypoint: flows/understand.py:understand_flow
    tags: [uri, understand]
    parameters: *params
    work_pool: *pool

  - name: uri-rehearse
    description: "Scopes, then imaginary rollouts into datasets/imaginary/*.parquet."
    entrypoint: flows/rehearse.py:rehearse_flow
    tags: [uri, rehearse]
    parameters: *params
    work_pool: *pool

  - name: uri-introspect
    description: "Uncertainty ensemble and CIQL training on the imaginary dataset."
    entrypoint: flows/introspect.py:introspect_flow
    tags: [uri, introspect]
    parameters: *params
    work_pool: *pool

  - name: uri-evaluate
    description: "Matches of the trained policies against the built-in opponents."
    entrypoint: flows/evaluate.py:evaluate_flow
    tags: [uri, evaluate]
    parameters: *params
    work_pool: *pool
