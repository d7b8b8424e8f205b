openapi: 3.1.0
info:
  title: rotoropt job service
  version: "1"
  description: |
    Aeroelastic optimization of composite helicopter rotors (Ganguli & Chopra 1995) as a job
    service. Errors are RFC 9457 `application/problem+json` documents with a stable kebab-case
    `code`; validation failures (422) list the offending fields as JSON Pointers in `errors`.
    Non-finite numbers cannot appear in JSON: results encode them as the strings "NaN",
    "Infinity" and "-Infinity". Integers must fit in 64 bits; a larger integer literal makes
    the body malformed JSON (400 `malformed-json`).

    Limits (docs/service.md): request targets up to 8 KiB (414 above), bodies up to 8 MiB for
    jobs and 64 KiB for section evaluations (413), bodies must be `application/json` (415), a
    request must accept the route's media type (406), a stalled body gets 408, a busy store or a
    request past the request timeout gets 503 with `Retry-After`, and a job whose estimated CPU
    time or result size exceeds the configured limits gets 422 naming the fields that drive it.
security:
  - apiKey: []
  - {}
paths:
  /v1/jobs:
    post:
      operationId: submitJob
      summary: Queue a job (section, sweep, modes, analysis, optimization)
      parameters:
        - name: Idempotency-Key
          in: header
          required: false
          description: Same key + same body → the same job; same key + different body → 409.
          schema: { type: string, maxLength: 255 }
      requestBody:
        required: true
        content:
          application/json:
            schema: { $ref: "#/components/schemas/JobSpec" }
            examples:
              section: { value: {"kind": "section", "spar": {"box": {"outer_width": 0.10668, "outer_height": 0.05588}, "material": {"e1": 141960000000.0, "e2": 9790000000.0, "g12": 6000000000.0, "nu12": 0.42, "density": 1600}, "ply_thickness": 0.000127, "angle_convention": "contour", "walls": {"top": "[0_3/(15/-15)_3/(45/-45)_2]_s", "bottom": "[0_3/(15/-15)_3/(45/-45)_2]_s", "left": "[0_3/(15/-15)_3/(45/-45)_2]_s", "right": "[0_3/(15/-15)_3/(45/-45)_2]_s"}, "design_variables": {}}, "derivatives": true} }
              preset: { value: { preset: baseline-b } }
      responses:
        "202":
          description: Queued (or the job already created with this Idempotency-Key)
          headers:
            Location: { schema: { type: string }, description: "/v1/jobs/{id}" }
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Job" }
          links:
            GetJob: { operationId: getJob, parameters: { id: "$response.body#/id" } }
            ListIterations: { operationId: listIterations, parameters: { id: "$response.body#/id" } }
            JobEvents: { operationId: jobEvents, parameters: { id: "$response.body#/id" } }
            CancelJob: { operationId: cancelJob, parameters: { id: "$response.body#/id" } }
            DeleteJob: { operationId: deleteJob, parameters: { id: "$response.body#/id" } }
        "400": { $ref: "#/components/responses/Problem" }
        "409": { $ref: "#/components/responses/Problem" }
        "413": { $ref: "#/components/responses/Problem" }
        "415": { $ref: "#/components/responses/Problem" }
        "422": { $ref: "#/components/responses/Problem" }
        "408": { $ref: "#/components/responses/Problem" }
        "406": { $ref: "#/components/responses/Problem" }
        "414": { $ref: "#/components/responses/Problem" }
        "503": { $ref: "#/components/responses/Busy" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "429": { $ref: "#/components/responses/TooManyRequests" }
    get:
      operationId: listJobs
      summary: List jobs, newest first, with cursor pagination
      parameters:
        - { name: state, in: query, schema: { $ref: "#/components/schemas/JobState" } }
        - { name: kind, in: query, schema: { type: string, enum: [section, sweep, modes, analysis, optimization] } }
        - { name: cursor, in: query, description: "next_cursor of the previous page", schema: { type: string } }
        - { name: tenant, in: query, description: "admin keys only: one tenant's jobs", schema: { type: string } }
        - { name: limit, in: query, schema: { type: integer, minimum: 1, maximum: 500, default: 50 } }
      responses:
        "200":
          description: One page
          content:
            application/json:
              schema:
                type: object
                required: [jobs, next_cursor]
                properties:
                  jobs: { type: array, items: { $ref: "#/components/schemas/Job" } }
                  next_cursor: { type: [string, "null"] }
        "400": { $ref: "#/components/responses/Problem" }
        "406": { $ref: "#/components/responses/Problem" }
        "414": { $ref: "#/components/responses/Problem" }
        "503": { $ref: "#/components/responses/Busy" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "429": { $ref: "#/components/responses/TooManyRequests" }
  /v1/jobs/{id}:
    get:
      operationId: getJob
      summary: State, progress, error, and the result when done
      parameters: [{ $ref: "#/components/parameters/JobId" }]
      responses:
        "200":
          description: The job
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Job" }
        "404": { $ref: "#/components/responses/Problem" }
        "406": { $ref: "#/components/responses/Problem" }
        "414": { $ref: "#/components/responses/Problem" }
        "503": { $ref: "#/components/responses/Busy" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "429": { $ref: "#/components/responses/TooManyRequests" }
    delete:
      operationId: deleteJob
      summary: Delete a finished job with its iterations and events (its audit entries stay)
      parameters: [{ $ref: "#/components/parameters/JobId" }]
      responses:
        "204": { description: Deleted }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "404": { $ref: "#/components/responses/Problem" }
        "406": { $ref: "#/components/responses/Problem" }
        "409": { $ref: "#/components/responses/Problem" }
        "414": { $ref: "#/components/responses/Problem" }
        "429": { $ref: "#/components/responses/TooManyRequests" }
        "503": { $ref: "#/components/responses/Busy" }
  /v1/jobs/{id}/iterations:
    get:
      operationId: listIterations
      summary: Stored iterations (JSON, or CSV with Accept text/csv)
      parameters:
        - { $ref: "#/components/parameters/JobId" }
        - { name: after, in: query, description: "only iterations with a larger number", schema: { type: integer } }
        - { name: limit, in: query, schema: { type: integer, minimum: 1, maximum: 1000, default: 100 } }
      responses:
        "200":
          description: |
            A page of iterations in ascending order. `next_after` is the `after` of the next page
            (null when this page is the last). CSV: a header row `iteration,<flattened record
            keys>`; the next page's `after` is in the `X-Next-After` header.
          content:
            application/json:
              schema:
                type: object
                required: [iterations, next_after]
                properties:
                  iterations:
                    type: array
                    items:
                      type: object
                      required: [iteration, record]
                      properties:
                        iteration: { type: integer }
                        record: { type: object }
                        attempt: { type: integer }
                        worker_id: { type: string }
                        created_at: { type: string, format: date-time }
                  next_after: { type: [integer, "null"] }
            text/csv:
              schema: { type: string }
        "400": { $ref: "#/components/responses/Problem" }
        "404": { $ref: "#/components/responses/Problem" }
        "406": { $ref: "#/components/responses/Problem" }
        "414": { $ref: "#/components/responses/Problem" }
        "503": { $ref: "#/components/responses/Busy" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "429": { $ref: "#/components/responses/TooManyRequests" }
  /v1/jobs/{id}/events:
    get:
      operationId: jobEvents
      summary: Server-Sent Events, one per iteration and per state change
      description: |
        Event types `state` (data `{"state"}`) and `iteration` (data `{"iteration", "record"}`);
        the event id is a sequence number; send `Last-Event-ID` to replay what followed it. The
        stream ends after the terminal state event.
      parameters:
        - { $ref: "#/components/parameters/JobId" }
        - name: Last-Event-ID
          in: header
          description: The id of the last event received; a value that is not an integer is 400.
          schema: { type: integer, minimum: 0 }
      responses:
        "200":
          description: Event stream
          content:
            text/event-stream:
              schema:
                description: One event; `data` is the JSON text of `{"state"}` or `{"iteration", "record"}`.
                type: object
                required: [event, data, id]
                properties:
                  event: { type: string, enum: [state, iteration] }
                  data: { type: string }
                  id: { type: string, pattern: "^[0-9]+$" }
        "400": { $ref: "#/components/responses/Problem" }
        "404": { $ref: "#/components/responses/Problem" }
        "406": { $ref: "#/components/responses/Problem" }
        "414": { $ref: "#/components/responses/Problem" }
        "503": { $ref: "#/components/responses/Busy" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "429": { $ref: "#/components/responses/TooManyRequests" }
  /v1/jobs/{id}/cancel:
    post:
      operationId: cancelJob
      summary: Cancel a job (at once if queued; at the next iteration if running)
      parameters: [{ $ref: "#/components/parameters/JobId" }]
      responses:
        "202":
          description: Cancelled, or cancellation requested (`cancel_requested`)
          content:
            application/json:
              schema: { $ref: "#/components/schemas/Job" }
        "404": { $ref: "#/components/responses/Problem" }
        "409": { $ref: "#/components/responses/Problem" }
        "415": { $ref: "#/components/responses/Problem" }
        "408": { $ref: "#/components/responses/Problem" }
        "406": { $ref: "#/components/responses/Problem" }
        "414": { $ref: "#/components/responses/Problem" }
        "503": { $ref: "#/components/responses/Busy" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "429": { $ref: "#/components/responses/TooManyRequests" }
  /v1/presets:
    get:
      operationId: listPresets
      summary: Built-in designs
      responses:
        "200":
          description: Names and descriptions
          content:
            application/json:
              schema:
                type: object
                properties:
                  presets:
                    type: array
                    items:
                      type: object
                      properties:
                        name: { type: string }
                        description: { type: string }
        "406": { $ref: "#/components/responses/Problem" }
        "414": { $ref: "#/components/responses/Problem" }
        "503": { $ref: "#/components/responses/Busy" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "429": { $ref: "#/components/responses/TooManyRequests" }
  /v1/presets/{name}:
    get:
      operationId: getPreset
      summary: One built-in design as a job document
      parameters:
        - { name: name, in: path, required: true, schema: { type: string } }
      responses:
        "200":
          description: The job document
          content:
            application/json:
              schema: { $ref: "#/components/schemas/JobSpec" }
        "404": { $ref: "#/components/responses/Problem" }
        "406": { $ref: "#/components/responses/Problem" }
        "414": { $ref: "#/components/responses/Problem" }
        "503": { $ref: "#/components/responses/Busy" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "429": { $ref: "#/components/responses/TooManyRequests" }
  /v1/sections/evaluate:
    post:
      operationId: evaluateSection
      summary: Evaluate a section job synchronously (body at most 64 KiB)
      requestBody:
        required: true
        content:
          application/json:
            schema: { $ref: "#/components/schemas/SectionEvaluation" }
            examples:
              baseline: { value: {"spar": {"box": {"outer_width": 0.10668, "outer_height": 0.05588}, "material": {"e1": 141960000000.0, "e2": 9790000000.0, "g12": 6000000000.0, "nu12": 0.42, "density": 1600}, "ply_thickness": 0.000127, "angle_convention": "contour", "walls": {"top": "[0_3/(15/-15)_3/(45/-45)_2]_s", "bottom": "[0_3/(15/-15)_3/(45/-45)_2]_s", "left": "[0_3/(15/-15)_3/(45/-45)_2]_s", "right": "[0_3/(15/-15)_3/(45/-45)_2]_s"}, "design_variables": {}}} }
      responses:
        "200":
          description: The section result (the same JSON a section job stores)
          content:
            application/json:
              schema: { type: object }
        "400": { $ref: "#/components/responses/Problem" }
        "413": { $ref: "#/components/responses/Problem" }
        "422": { $ref: "#/components/responses/Problem" }
        "415": { $ref: "#/components/responses/Problem" }
        "408": { $ref: "#/components/responses/Problem" }
        "406": { $ref: "#/components/responses/Problem" }
        "414": { $ref: "#/components/responses/Problem" }
        "503": { $ref: "#/components/responses/Busy" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "429": { $ref: "#/components/responses/TooManyRequests" }
  /healthz:
    get:
      operationId: healthz
      summary: The process is alive
      responses:
        "200":
          description: OK
          content:
            application/json:
              schema: { type: object, required: [status], properties: { status: { const: ok } } }
        "406": { $ref: "#/components/responses/Problem" }
        "414": { $ref: "#/components/responses/Problem" }
        "503": { $ref: "#/components/responses/Busy" }
  /readyz:
    get:
      operationId: readyz
      summary: The database is reachable
      responses:
        "200":
          description: Ready
          content:
            application/json:
              schema:
                type: object
                required: [status, database]
                properties:
                  status: { const: ready }
                  database: { type: string, enum: [sqlite, postgres] }
        "503": { $ref: "#/components/responses/Busy" }
        "406": { $ref: "#/components/responses/Problem" }
        "414": { $ref: "#/components/responses/Problem" }
  /metrics:
    get:
      operationId: metrics
      summary: Prometheus text exposition
      responses:
        "200":
          description: Metrics
          content:
            text/plain:
              schema: { type: string }
        "406": { $ref: "#/components/responses/Problem" }
        "414": { $ref: "#/components/responses/Problem" }
        "503": { $ref: "#/components/responses/Busy" }
        "401": { $ref: "#/components/responses/Unauthorized" }
        "403": { $ref: "#/components/responses/Problem" }
        "429": { $ref: "#/components/responses/TooManyRequests" }
  /openapi.json:
    get:
      operationId: openapi
      summary: This document as JSON
      responses:
        "200":
          description: OpenAPI 3.1 document
          content:
            application/json:
              schema: { type: object }
        "406": { $ref: "#/components/responses/Problem" }
        "414": { $ref: "#/components/responses/Problem" }
        "503": { $ref: "#/components/responses/Busy" }
components:
  parameters:
    JobId:
      name: id
      in: path
      required: true
      schema: { type: string, format: uuid }
  securitySchemes:
    apiKey:
      type: http
      scheme: bearer
      description: "`rotoropt keys create --tenant NAME` prints a key `rk_<id>_<secret>`; send `Authorization: Bearer <key>`. Required off a loopback bind or once any key exists (`serve --auth`)."
  responses:
    Unauthorized:
      description: No valid API key
      headers:
        WWW-Authenticate: { schema: { type: string } }
      content:
        application/problem+json:
          schema: { $ref: "#/components/schemas/Problem" }
    TooManyRequests:
      description: A quota or the per-key rate limit; retry after `Retry-After` seconds
      headers:
        Retry-After: { schema: { type: integer }, description: seconds }
      content:
        application/problem+json:
          schema: { $ref: "#/components/schemas/Problem" }
    Problem:
      description: RFC 9457 problem
      content:
        application/problem+json:
          schema: { $ref: "#/components/schemas/Problem" }
    Busy:
      description: The store is busy or the request timed out; retry after `Retry-After` seconds
      headers:
        Retry-After: { schema: { type: integer }, description: seconds }
      content:
        application/problem+json:
          schema: { $ref: "#/components/schemas/Problem" }
  schemas:
    JobState:
      type: string
      enum: [queued, running, retrying, succeeded, failed, cancelled]
    JobSpec:
      description: |
        A job document (DESIGN.md §3.2, docs/service.md): `kind` selects the job, or `preset`
        names a built-in document whose members the others override (RFC 7386). Unknown fields
        are errors; the members of each kind are described in README.md and docs/.
      oneOf:
        - { $ref: "#/components/schemas/SectionJob" }
        - { $ref: "#/components/schemas/ModesJob" }
        - { $ref: "#/components/schemas/AnalysisJob" }
        - { $ref: "#/components/schemas/SweepJob" }
        - { $ref: "#/components/schemas/OptimizationJob" }
        - { $ref: "#/components/schemas/PresetJob" }
    Notify:
      type: object
      description: POST the job's summary here when it ends, signed with the tenant's secret (docs/service.md, "Webhooks"); the host must be on the server's --webhook-allow list.
      required: [url]
      properties:
        url: { type: string, maxLength: 2048, pattern: "^http://" }
      additionalProperties: false
    PresetJob:
      type: object
      required: [preset]
      properties:
        preset: { type: string, maxLength: 256, description: "a name from GET /v1/presets" }
      additionalProperties: true
    SectionJob:
      type: object
      required: [kind, spar]
      properties:
        notify: { $ref: "#/components/schemas/Notify" }
        kind: { const: section }
        spar: { $ref: "#/components/schemas/Spar" }
        derivatives: { type: boolean }
      additionalProperties: false
    SectionEvaluation:
      description: A section job; `kind` may be left out.
      type: object
      required: [spar]
      properties:
        kind: { const: section }
        spar: { $ref: "#/components/schemas/Spar" }
        derivatives: { type: boolean }
      additionalProperties: false
    Spar:
      type: object
      description: Box, material, ply thickness and the four walls in the paper's stacking notation (SI).
      required: [box, material, ply_thickness, walls]
      properties:
        box: { type: object }
        material: { type: object }
        ply_thickness: { type: number, exclusiveMinimum: 0 }
        walls:
          type: object
          required: [top, bottom, left, right]
          properties:
            top: { type: [string, array], maxLength: 4096 }
            bottom: { type: [string, array], maxLength: 4096 }
            left: { type: [string, array], maxLength: 4096 }
            right: { type: [string, array], maxLength: 4096 }
        design_variables: { type: object, additionalProperties: { type: number } }
      additionalProperties: true
    ModesJob:
      type: object
      required: [kind, rotor, blade]
      properties:
        notify: { $ref: "#/components/schemas/Notify" }
        kind: { const: modes }
        rotor: { type: object }
        blade: { type: object }
        discretization: { type: object }
        output: { type: object }
      additionalProperties: false
    AnalysisJob:
      type: object
      required: [kind, rotor, blade, flight]
      properties:
        notify: { $ref: "#/components/schemas/Notify" }
        kind: { const: analysis }
        rotor: { type: object }
        blade: { type: object }
        flight: { type: object }
        discretization: { type: object }
        aero: { type: object }
        inflow: { type: object }
        settings: { type: object }
        sensitivities: { type: boolean }
      additionalProperties: false
    SweepJob:
      type: object
      required: [kind, of, sweep]
      properties:
        notify: { $ref: "#/components/schemas/Notify" }
        kind: { const: sweep }
        of: { type: string, enum: [section, modes, analysis] }
        sweep:
          type: object
          required: [variable, values]
          properties:
            variable: { type: string, maxLength: 4096 }
            values: { type: array, items: { type: number }, minItems: 1, maxItems: 10000 }
          additionalProperties: false
      additionalProperties: true
    OptimizationJob:
      type: object
      required: [kind, rotor, blade, flight, design_variables]
      properties:
        notify: { $ref: "#/components/schemas/Notify" }
        kind: { const: optimization }
        rotor: { type: object }
        blade: { type: object }
        flight: { type: object }
        design_variables: { type: object }
        constraints: { type: object }
        optimizer: { type: object }
      additionalProperties: true
    Job:
      type: object
      required: [id, kind, state, progress]
      properties:
        id: { type: string, format: uuid }
        kind: { type: string }
        state: { $ref: "#/components/schemas/JobState" }
        progress: { type: number, minimum: 0, maximum: 1 }
        progress_message: { type: [string, "null"] }
        tenant: { type: string }
        key_id: { type: [string, "null"], description: "admins only" }
        notify:
          type: object
          properties:
            url: { type: string }
            state: { type: [string, "null"], enum: [pending, delivered, failed, null] }
            deliveries: { type: array, items: { type: object } }
        audit:
          type: array
          description: admins only
          items:
            type: object
            properties:
              action: { type: string, enum: [submitted, cancelled, deleted] }
              tenant: { type: [string, "null"] }
              key_id: { type: [string, "null"] }
              at: { type: string, format: date-time }
        attempts: { type: integer }
        max_attempts: { type: integer }
        cancel_requested: { type: boolean }
        created_at: { type: string, format: date-time }
        started_at: { type: [string, "null"], format: date-time }
        finished_at: { type: [string, "null"], format: date-time }
        spec: { $ref: "#/components/schemas/JobSpec" }
        result: { type: object, description: "what `rotoropt run` prints" }
        error:
          type: object
          properties:
            code: { type: string }
            message: { type: string }
            details: {}
    Problem:
      type: object
      required: [type, title, status, code]
      properties:
        type: { type: string }
        title: { type: string }
        status: { type: integer }
        detail: { type: string }
        code: { type: string }
        errors:
          type: array
          items:
            type: object
            required: [path, message]
            properties:
              path: { type: string, description: JSON Pointer (RFC 6901) }
              message: { type: string }
