openapi: 3.0.3
info:
  title: otquad
  version: 0.1.0
  description: |
    Density-controlled quad meshing as a job service. Upload a triangle mesh of a topological
    disk and a density spec; a worker runs conformal map -> optimal transport -> quad grid and
    keeps the results. Every error is RFC 9457 problem+json (schemas/problem.schema.json) with
    `type` https://otquad.example/problems/<slug>:

    | slug | status | when |
    |---|---|---|
    | malformed-request | 400 | unparsable JSON spec, missing `mesh` part, bad query value |
    | unauthorized | 401 | API keys configured and no valid `Authorization: Bearer` |
    | not-found | 404 | unknown route, unknown job, or another key's job |
    | method-not-allowed | 405 | |
    | not-finished | 409 | result/trace/report of a job that has not succeeded |
    | idempotency-in-flight | 409 | the first request with this Idempotency-Key is still running |
    | length-required | 411 | chunked upload or body without Content-Length |
    | payload-too-large | 413 | Content-Length over --max-upload-mb (answered before the body is read) |
    | mesh-too-large | 413 | vertex or face count over --max-vertices / --max-faces |
    | unsupported-encoding | 415 | any request Content-Encoding |
    | unsupported-media-type | 415 | POST /v1/jobs not multipart/form-data |
    | unsupported-mesh-format | 415 | mesh file name not .obj/.off/.ply/.stl (optionally .gz) |
    | invalid-spec | 422 | spec breaks the schema or does not fit the mesh; `errors[].pointer` |
    | invalid-mesh | 422 | mesh is not a disk; `errors[].code` are the validation rule codes |
    | idempotency-mismatch | 422 | Idempotency-Key reused with another payload |
    | too-many-streams | 429 | open event streams at --max-streams (Retry-After) |
    | queue-full | 503 | --queue-max jobs queued (Retry-After) |
    | draining | 503 | the server is shutting down (Retry-After) |
    | not-ready | 503 | store or disk unusable |
    | internal | 500 | a bug; the detail only names the request id |
servers:
  - url: http://127.0.0.1:8080
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: Only when the server runs with --api-keys. A job is visible to the key that created it.
  parameters:
    JobId:
      name: id
      in: path
      required: true
      schema: {type: string, pattern: '^[0-9a-f]{32}$'}
  schemas:
    Job: {$ref: 'schemas/job.schema.json'}
    Problem: {$ref: 'schemas/problem.schema.json'}
    Report: {$ref: 'schemas/report.schema.json'}
    Trace: {$ref: 'schemas/trace.schema.json'}
    DensitySpec: {$ref: 'schemas/density_spec.schema.json'}
  responses:
    Problem:
      description: Error (see the table above)
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
security:
  - {}
  - bearer: []
paths:
  /v1/jobs:
    post:
      summary: Submit a job
      description: |
        Answers 202 only after the upload and the job record are durable (fsynced files, committed
        SQLite row). With `Idempotency-Key`, the same key and payload replays the original job
        (header `Idempotent-Replayed: true`).
      parameters:
        - {name: Idempotency-Key, in: header, required: false, schema: {type: string, maxLength: 255}}
      requestBody:
        required: true
        content:
          multipart/form-data:
            schema:
              type: object
              required: [mesh]
              properties:
                mesh: {type: string, format: binary, description: 'OBJ, OFF, PLY or STL (optionally gzip, name ends .gz); the file name selects the format'}
                spec: {$ref: '#/components/schemas/DensitySpec'}
      responses:
        '202':
          description: Accepted
          headers:
            Location: {schema: {type: string}, description: 'the job: /v1/jobs/{id}'}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Job'}
        '400': {$ref: '#/components/responses/Problem'}
        '401': {$ref: '#/components/responses/Problem'}
        '409': {$ref: '#/components/responses/Problem'}
        '411': {$ref: '#/components/responses/Problem'}
        '413': {$ref: '#/components/responses/Problem'}
        '415': {$ref: '#/components/responses/Problem'}
        '422': {$ref: '#/components/responses/Problem'}
        '503': {$ref: '#/components/responses/Problem'}
    get:
      summary: List jobs (newest first, keyset pagination)
      parameters:
        - {name: page_size, in: query, schema: {type: integer, minimum: 1, maximum: 100, default: 20}}
        - {name: page_token, in: query, schema: {type: string}, description: next_page_token of the previous page}
      responses:
        '200':
          description: A page of jobs
          content:
            application/json:
              schema:
                type: object
                required: [jobs, next_page_token]
                properties:
                  jobs: {type: array, items: {$ref: '#/components/schemas/Job'}}
                  next_page_token: {type: string, nullable: true}
        '400': {$ref: '#/components/responses/Problem'}
        '401': {$ref: '#/components/responses/Problem'}
  /v1/jobs/{id}:
    parameters: [{$ref: '#/components/parameters/JobId'}]
    get:
      summary: The job's state, progress (stage, Newton iteration, current error), timings, failure, links; a succeeded job also its report's warnings
      responses:
        '200':
          description: The job
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Job'}
        '404': {$ref: '#/components/responses/Problem'}
    delete:
      summary: Cancel
      description: A queued job is cancelled at once (200). A running job's stop token fires and it stops at its next Newton iteration (202; poll for `cancelled`). A finished job is returned unchanged (200).
      responses:
        '200': {description: Cancelled or already finished, content: {application/json: {schema: {$ref: '#/components/schemas/Job'}}}}
        '202': {description: Stopping, content: {application/json: {schema: {$ref: '#/components/schemas/Job'}}}}
        '404': {$ref: '#/components/responses/Problem'}
  /v1/jobs/{id}/events:
    parameters: [{$ref: '#/components/parameters/JobId'}]
    get:
      summary: Server-Sent Events
      description: |
        `event: state` (data: {id, state, attempts, failure?}), `event: progress` (data: {stage,
        iteration, error}; at most one per --sse-progress-ms, every stage change), and a final
        `event: done`. Each event has an increasing `id:`; reconnect with `Last-Event-ID` to get only
        later events. `: keep-alive` comments every --sse-heartbeat-s. At most --max-streams open (429).
      parameters:
        - {name: Last-Event-ID, in: header, required: false, schema: {type: string}}
      responses:
        '200': {description: The stream, content: {text/event-stream: {schema: {type: string}}}}
        '404': {$ref: '#/components/responses/Problem'}
        '429': {$ref: '#/components/responses/Problem'}
  /v1/jobs/{id}/result:
    parameters: [{$ref: '#/components/parameters/JobId'}]
    get:
      summary: The quad mesh
      parameters:
        - {name: format, in: query, schema: {type: string, enum: [obj, vtk, msh, inp], default: obj}, description: 'OBJ, legacy VTK, Gmsh 2.2, Abaqus S4'}
      responses:
        '200': {description: The mesh file, content: {model/obj: {}, text/plain: {}}}
        '400': {$ref: '#/components/responses/Problem'}
        '404': {$ref: '#/components/responses/Problem'}
        '409': {$ref: '#/components/responses/Problem'}
  /v1/jobs/{id}/trace:
    parameters: [{$ref: '#/components/parameters/JobId'}]
    get:
      summary: Convergence trace (conformal report, one record per OT Newton iteration)
      responses:
        '200': {description: The trace, content: {application/json: {schema: {$ref: '#/components/schemas/Trace'}}}}
        '404': {$ref: '#/components/responses/Problem'}
        '409': {$ref: '#/components/responses/Problem'}
  /v1/jobs/{id}/report:
    parameters: [{$ref: '#/components/parameters/JobId'}]
    get:
      summary: The run report (the CLI's `otquad run --report`)
      responses:
        '200': {description: The report, content: {application/json: {schema: {$ref: '#/components/schemas/Report'}}}}
        '404': {$ref: '#/components/responses/Problem'}
        '409': {$ref: '#/components/responses/Problem'}
  /healthz:
    get:
      summary: The process answers (no dependency checks)
      security: [{}]
      responses:
        '200': {description: OK, content: {application/json: {schema: {type: object}}}}
  /readyz:
    get:
      summary: Ready for work
      description: 503 while draining, when the store or the data folder is unusable, or when the queue is full.
      security: [{}]
      responses:
        '200': {description: Ready, content: {application/json: {schema: {type: object}}}}
        '503': {$ref: '#/components/responses/Problem'}
  /metrics:
    get:
      summary: Prometheus text format 0.0.4
      description: otquad_jobs_submitted_total, otquad_jobs_finished_total{outcome}, otquad_jobs_queued, otquad_jobs_running, otquad_job_duration_seconds, otquad_ot_iterations, otquad_http_requests_total{route,method,code}, otquad_http_request_duration_seconds{route}, otquad_sse_streams, otquad_resident_memory_bytes, otquad_draining, otquad_jobs_expired_total.
      security: [{}]
      responses:
        '200': {description: Metrics, content: {text/plain: {schema: {type: string}}}}
  /v1/openapi.yaml:
    get:
      summary: This document
      security: [{}]
      responses:
        '200': {description: OpenAPI 3, content: {application/yaml: {schema: {type: string}}}}
