openapi: 3.1.0
info:
  title: gaitkeeper
  description: Recognise people by their gait and generate walks in their style. Errors are RFC 9457 problem+json.
  license:
    name: MIT OR Apache-2.0
    identifier: MIT OR Apache-2.0
  version: 0.1.0
paths:
  /health/live:
    get:
      tags:
      - operations
      operationId: live
      responses:
        '200':
          description: The process is up
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Health'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /health/ready:
    get:
      tags:
      - operations
      operationId: ready
      responses:
        '200':
          description: Migrated, registry loaded, database answering
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Health'
        '503':
          description: Not ready (starting, draining, or database down)
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /metrics:
    get:
      tags:
      - operations
      operationId: metrics
      responses:
        '200':
          description: Prometheus text exposition
          content:
            text/plain: {}
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/audit:
    get:
      tags:
      - admin
      operationId: audit
      parameters:
      - name: before
        in: query
        description: Only events before this Unix time in milliseconds (the `next_before` of the previous page).
        required: false
        schema:
          type: integer
          format: int64
      - name: limit
        in: query
        description: Page size, 1 to 500 (default 100).
        required: false
        schema:
          type: integer
          format: int64
          maximum: 500
          minimum: 1
      responses:
        '200':
          description: Newest events first
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/AuditList'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - admin
  /v1/gallery/import:
    post:
      tags:
      - bundles
      operationId: import_gallery
      parameters:
      - name: allow_unsigned
        in: query
        description: |-
          Accept bundles that are unsigned or signed by a deployment this one does not trust
          (admin keys only; every other check still applies). Default false.
        required: false
        schema:
          type: boolean
      requestBody:
        description: One bundle per line, as `GET /v1/subjects/{id}/export` answers it (at most 20,000 per request)
        content:
          application/x-ndjson:
            schema:
              type: string
        required: true
      responses:
        '200':
          description: Every bundle imported; their active versions serve at once
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/GalleryImported'
        '403':
          description: allow_unsigned without an admin key
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '409':
          description: 'A subject exists already (or appears twice): `item` names it; the bundles before its batch (`imported`) were stored, none of its batch'
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '413':
          description: A bundle over the bundle size limit, or too many bundles
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: 'A bundle with a bad checksum or signature, or content a trained model could not have: `item` names it; `imported` bundles before its batch were stored, none of its batch'
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - enroll
  /v1/identify:
    post:
      tags:
      - recognition
      operationId: identify
      parameters:
      - name: top_k
        in: query
        description: Candidates returned, 1 to 100 (default 5).
        required: false
        schema:
          type: integer
          maximum: 100
          minimum: 1
      - name: threshold
        in: query
        description: |-
          A stricter decision threshold on the normalised score than the deployment's (default 3.0
          under Z-norm; another normalisation's own default otherwise); a looser one needs an admin
          key (403 otherwise).
        required: false
        schema:
          type: number
          format: double
          maximum: 1000000
          minimum: -1000000
      - name: normalisation
        in: query
        description: |-
          Score normalisation: `z_norm` (default: impostor standard deviations above the model's
          impostor mean, measured on the shipped cohort), `reference` (against the model's own
          training fit only), `ubm` (ratio against the shipped background model), `t_norm`
          (against the other models' scores for the walk) or `zt_norm`.
        required: false
        schema:
          type: string
      - name: min_speed_m_s
        in: query
        description: |-
          A higher walking-speed floor of the quality gate in m/s than the deployment's (default
          0.1); a lower one (0 for treadmills) needs an admin key.
        required: false
        schema:
          type: number
          format: double
          maximum: 100
          minimum: 0
      requestBody:
        description: 'The probe walk: `asf` and `amc`, or one `bvh` (plain or gzip)'
        content:
          multipart/form-data:
            schema:
              $ref: '#/components/schemas/WalkForm'
        required: true
      responses:
        '200':
          description: Decision, threshold, top candidates
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/IdentifyView'
        '403':
          description: A looser threshold or speed floor than the deployment's, without an admin key
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '413':
          description: Body too large
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '415':
          description: Not multipart/form-data
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: Unreadable walk (with line/column), layout mismatch, or too short
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '503':
          description: Saturated
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - identify
  /v1/jobs/{job_id}:
    get:
      tags:
      - training
      operationId: get_job
      parameters:
      - name: job_id
        in: path
        required: true
        schema:
          type: string
      responses:
        '200':
          description: State and progress
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/JobView'
        '404':
          description: No such job
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - read
  /v1/keys:
    get:
      tags:
      - admin
      operationId: list_keys
      responses:
        '200':
          description: Every key, revoked ones included
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/KeyList'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - admin
    post:
      tags:
      - admin
      operationId: create_key
      parameters:
      - name: Idempotency-Key
        in: header
        description: Makes retries safe
        required: false
        schema:
          type:
          - string
          - 'null'
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/NewKeyBody'
        required: true
      responses:
        '201':
          description: Created; the secret is shown once (a replay by Idempotency-Key describes the key without it)
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/KeyCreated'
        '403':
          description: Not an admin key
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: Invalid fields
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - admin
  /v1/keys/{key_id}:
    delete:
      tags:
      - admin
      operationId: revoke_key
      parameters:
      - name: key_id
        in: path
        required: true
        schema:
          type: string
      responses:
        '204':
          description: Revoked
        '404':
          description: No such live key
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - admin
  /v1/keys/{key_id}/rotate:
    post:
      tags:
      - admin
      operationId: rotate_key
      parameters:
      - name: key_id
        in: path
        required: true
        schema:
          type: string
      - name: grace_s
        in: query
        description: Seconds the old key keeps working (default 86400; 0 = stop now).
        required: false
        schema:
          type: integer
          format: int64
          maximum: 2592000
          minimum: 0
      responses:
        '201':
          description: A new key with the same scopes; the old one expires after the grace period
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/KeyCreated'
        '404':
          description: No such live key (revoked and expired keys cannot be rotated)
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - admin
  /v1/positions:
    post:
      tags:
      - samples
      operationId: positions
      requestBody:
        description: 'One walk: `asf` and one `amc`, or one `bvh` (plain or gzip)'
        content:
          multipart/form-data:
            schema:
              $ref: '#/components/schemas/WalkForm'
        required: true
      responses:
        '200':
          description: 'Forward kinematics of the walk as NDJSON: a header line `{"fps","units":"m","up":"y","joints","parents","frame_count"}`, then one `[[x, y, z] per joint]` line per frame. Nothing is stored; any valid key may ask.'
          content:
            application/x-ndjson: {}
        '413':
          description: Body too large
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '415':
          description: Not multipart/form-data
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: Unreadable walk (with line/column)
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer: []
  /v1/subjects:
    get:
      tags:
      - subjects
      operationId: list_subjects
      parameters:
      - name: cursor
        in: query
        description: '`next_cursor` of the previous page.'
        required: false
        schema:
          type: string
      - name: limit
        in: query
        description: Page size, 1 to 100 (default 20).
        required: false
        schema:
          type: integer
          format: int32
          maximum: 100
          minimum: 1
      responses:
        '200':
          description: A page of subjects in id order
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/SubjectList'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - read
    post:
      tags:
      - subjects
      operationId: create_subject
      parameters:
      - name: Idempotency-Key
        in: header
        description: Makes retries safe
        required: false
        schema:
          type:
          - string
          - 'null'
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/NewSubjectBody'
        required: true
      responses:
        '201':
          description: Enrolled
          headers:
            location:
              schema:
                type: string
              description: The subject's URL
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/SubjectView'
        '409':
          description: The id is taken
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: Invalid fields
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - enroll
  /v1/subjects/import:
    post:
      tags:
      - bundles
      operationId: import_bundle
      parameters:
      - name: allow_unsigned
        in: query
        description: |-
          Accept a bundle that is unsigned or signed by a deployment this one does not trust
          (admin keys only; every other check still applies). Default false.
        required: false
        schema:
          type: boolean
      - name: Idempotency-Key
        in: header
        description: Makes retries safe
        required: false
        schema:
          type:
          - string
          - 'null'
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/Bundle'
        required: true
      responses:
        '201':
          description: Imported; its active version serves at once
          headers:
            location:
              schema:
                type: string
              description: The subject's URL
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Imported'
        '403':
          description: allow_unsigned without an admin key
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '409':
          description: The subject exists
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: Bad checksum or signature, or content a trained model or a new subject could not have
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - enroll
  /v1/subjects/{subject_id}:
    get:
      tags:
      - subjects
      operationId: get_subject
      parameters:
      - name: subject_id
        in: path
        required: true
        schema:
          type: string
      responses:
        '200':
          description: The subject
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/SubjectView'
        '404':
          description: No such subject
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - read
    delete:
      tags:
      - subjects
      operationId: delete_subject
      parameters:
      - name: subject_id
        in: path
        required: true
        schema:
          type: string
      responses:
        '200':
          description: 'Erased: samples, every model version, jobs, cached state'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ErasureView'
        '404':
          description: No such subject
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - enroll
  /v1/subjects/{subject_id}/export:
    get:
      tags:
      - bundles
      operationId: export_subject
      parameters:
      - name: subject_id
        in: path
        required: true
        schema:
          type: string
      responses:
        '200':
          description: The subject, its skeleton and every model version (no samples); `checksum` is sha256 of `payload`, `signature` this deployment's HMAC
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Bundle'
        '404':
          description: No such subject
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - read
  /v1/subjects/{subject_id}/generate:
    post:
      tags:
      - generation
      operationId: generate
      parameters:
      - name: subject_id
        in: path
        required: true
        schema:
          type: string
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/GenerateBody'
        required: true
      responses:
        '200':
          description: 'The walk, sent in chunks: AMC (text/plain), BVH or NDJSON joint positions'
          content:
            text/plain: {}
            application/x-bvh: {}
            application/x-ndjson: {}
        '404':
          description: No such subject
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '409':
          description: The subject has no model yet
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: Invalid options
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - generate
  /v1/subjects/{subject_id}/models:
    get:
      tags:
      - models
      operationId: list_models
      parameters:
      - name: subject_id
        in: path
        required: true
        schema:
          type: string
      responses:
        '200':
          description: Every version, oldest first
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ModelList'
        '404':
          description: No such subject
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - read
  /v1/subjects/{subject_id}/models/{version}:
    get:
      tags:
      - models
      operationId: get_model
      parameters:
      - name: subject_id
        in: path
        required: true
        schema:
          type: string
      - name: version
        in: path
        required: true
        schema:
          type: integer
          format: int64
      responses:
        '200':
          description: The version and its fit report
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ModelView'
        '404':
          description: No such version
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - read
  /v1/subjects/{subject_id}/models/{version}/activate:
    post:
      tags:
      - models
      operationId: activate_model
      parameters:
      - name: subject_id
        in: path
        required: true
        schema:
          type: string
      - name: version
        in: path
        required: true
        schema:
          type: integer
          format: int64
      responses:
        '200':
          description: The version now serves
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ModelView'
        '404':
          description: No such version
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - enroll
  /v1/subjects/{subject_id}/samples:
    get:
      tags:
      - samples
      operationId: list_samples
      parameters:
      - name: subject_id
        in: path
        required: true
        schema:
          type: string
      responses:
        '200':
          description: The subject's samples, oldest first
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/SampleList'
        '404':
          description: No such subject
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - read
    post:
      tags:
      - samples
      operationId: upload_samples
      parameters:
      - name: subject_id
        in: path
        required: true
        schema:
          type: string
      - name: Idempotency-Key
        in: header
        description: Makes retries safe
        required: false
        schema:
          type:
          - string
          - 'null'
      requestBody:
        description: '`asf` (optional when a skeleton is stored) and one or more `amc` parts, or one or more BVH walks (`bvh` or `amc` parts) and no `asf`; plain or gzip. A subject''s walks are all AMC on its ASF or all BVH on one rig'
        content:
          multipart/form-data:
            schema:
              $ref: '#/components/schemas/WalkForm'
        required: true
      responses:
        '201':
          description: At least one sample stored; per-file results
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/UploadResult'
        '404':
          description: No such subject
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '409':
          description: 'No skeleton to read the walks with, the subject has as many samples as it may, or (type `duplicate-walk`) every walk sent is one the subject holds already: the same motion values, whatever the compression, comments or line endings. Such files are listed in `rejected` when others were stored'
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '413':
          description: Body too large, or its files decompress to more than the request's budget
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '415':
          description: Not multipart/form-data
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: 'No file could be stored; `line`/`column` locate the error. Type `layout-mismatch`: the walks are on another rig or format than the subject''s stored walks'
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - enroll
  /v1/subjects/{subject_id}/samples/{sample_id}:
    delete:
      tags:
      - samples
      operationId: delete_sample
      parameters:
      - name: subject_id
        in: path
        required: true
        schema:
          type: string
      - name: sample_id
        in: path
        required: true
        schema:
          type: string
      responses:
        '204':
          description: Deleted
        '404':
          description: No such sample
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - enroll
  /v1/subjects/{subject_id}/samples/{sample_id}/positions:
    get:
      tags:
      - samples
      operationId: sample_positions
      parameters:
      - name: subject_id
        in: path
        required: true
        schema:
          type: string
      - name: sample_id
        in: path
        required: true
        schema:
          type: string
      responses:
        '200':
          description: 'Forward kinematics of a stored sample, in the NDJSON of `POST /v1/positions`: the walk as it was enrolled, to replay it.'
          content:
            application/x-ndjson: {}
        '403':
          description: The key lacks the `enroll` scope (a `read` key never sees walks)
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such subject or sample
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - enroll
  /v1/subjects/{subject_id}/skeleton:
    put:
      tags:
      - samples
      operationId: set_skeleton
      parameters:
      - name: subject_id
        in: path
        required: true
        schema:
          type: string
      requestBody:
        description: The ASF file, plain or gzip
        content:
          application/octet-stream:
            schema:
              type: string
        required: true
      responses:
        '200':
          description: Stored; it replaces an earlier skeleton
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/SubjectView'
        '404':
          description: No such subject
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '413':
          description: Body too large
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: Unreadable ASF, or joint channels other than the stored skeleton's or the active model's
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - enroll
  /v1/subjects/{subject_id}/train:
    post:
      tags:
      - training
      operationId: start_training
      parameters:
      - name: subject_id
        in: path
        required: true
        schema:
          type: string
      - name: Idempotency-Key
        in: header
        description: Makes retries safe
        required: false
        schema:
          type:
          - string
          - 'null'
      responses:
        '202':
          description: Queued; poll the Location; the old version serves until the new one is active
          headers:
            location:
              schema:
                type: string
              description: The job's URL
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/JobView'
        '404':
          description: No such subject
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '409':
          description: No samples yet
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '503':
          description: Training queue full
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - enroll
  /v1/subjects/{subject_id}/verify:
    post:
      tags:
      - recognition
      operationId: verify
      parameters:
      - name: subject_id
        in: path
        required: true
        schema:
          type: string
      - name: top_k
        in: query
        description: Candidates returned, 1 to 100 (default 5).
        required: false
        schema:
          type: integer
          maximum: 100
          minimum: 1
      - name: threshold
        in: query
        description: |-
          A stricter decision threshold on the normalised score than the deployment's (default 3.0
          under Z-norm; another normalisation's own default otherwise); a looser one needs an admin
          key (403 otherwise).
        required: false
        schema:
          type: number
          format: double
          maximum: 1000000
          minimum: -1000000
      - name: normalisation
        in: query
        description: |-
          Score normalisation: `z_norm` (default: impostor standard deviations above the model's
          impostor mean, measured on the shipped cohort), `reference` (against the model's own
          training fit only), `ubm` (ratio against the shipped background model), `t_norm`
          (against the other models' scores for the walk) or `zt_norm`.
        required: false
        schema:
          type: string
      - name: min_speed_m_s
        in: query
        description: |-
          A higher walking-speed floor of the quality gate in m/s than the deployment's (default
          0.1); a lower one (0 for treadmills) needs an admin key.
        required: false
        schema:
          type: number
          format: double
          maximum: 100
          minimum: 0
      requestBody:
        description: 'The probe walk: `amc`, and `asf` unless the subject''s stored skeleton applies; or one `bvh`'
        content:
          multipart/form-data:
            schema:
              $ref: '#/components/schemas/WalkForm'
        required: true
      responses:
        '200':
          description: Accepted or not, with the claimed subject's scores
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/VerifyView'
        '403':
          description: A looser threshold or speed floor than the deployment's, without an admin key
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such subject
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '409':
          description: The subject has no model yet
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '413':
          description: Body too large
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '415':
          description: Not multipart/form-data
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: Unreadable walk or layout mismatch
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        default:
          description: An error, as RFC 9457 problem+json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - bearer:
        - identify
components:
  schemas:
    AuditList:
      type: object
      required:
      - events
      properties:
        events:
          type: array
          items:
            $ref: '#/components/schemas/AuditView'
        next_before:
          type:
          - integer
          - 'null'
          format: int64
    AuditView:
      type: object
      description: One audit event (never motion data).
      required:
      - id
      - at
      - at_ms
      - actor
      - action
      - outcome
      properties:
        action:
          type: string
        actor:
          type: string
          description: Key id of the caller, or `retention`.
        at:
          type: string
          format: date-time
        at_ms:
          type: integer
          format: int64
        id:
          type: string
        outcome:
          type: string
        request_id:
          type:
          - string
          - 'null'
        subject_id:
          type:
          - string
          - 'null'
    Bundle:
      type: object
      description: A bundle as exchanged.
      required:
      - format
      - checksum
      - payload
      properties:
        checksum:
          type: string
          description: '`sha256:` and the hex digest of `payload`.'
        format:
          type: string
          description: Always `gaitkeeper-bundle/1`.
        payload:
          type: string
          description: JSON text of the subject, its skeleton and its model versions.
        signature:
          type:
          - string
          - 'null'
          description: |-
            `hmac-sha256:<key id>:<hex>` of the format and payload, by the exporting deployment's
            key. Imports accept this deployment's and trusted deployments' signatures; an admin may
            import an unsigned or foreign bundle explicitly.
    CandidateView:
      type: object
      description: One subject's scores.
      required:
      - subject_id
      - model_version
      - score
      - log_likelihood
      - log_likelihood_per_frame
      properties:
        log_likelihood:
          type: number
          format: double
          description: Raw log-likelihood of the walk's joint angles (nats).
        log_likelihood_per_frame:
          type: number
          format: double
          description: |-
            Raw log-likelihood per frame. Not the ranking key: it only orders candidates of equal
            `score`.
        model_version:
          type: integer
          format: int64
          description: The model version that scored the walk.
        score:
          type: number
          format: double
          description: |-
            The ranking key, compared with `threshold`: the normalised score under the request's
            `normalisation` (by default `ubm`: the median over frames of the log-likelihood ratio
            against the background model, nats per frame per channel).
        subject_id:
          type: string
    DecisionView:
      type: string
      description: '`match` or `unknown`.'
      enum:
      - match
      - unknown
    ErasureView:
      type: object
      description: What an erasure removed.
      required:
      - subject_id
      - samples
      - model_versions
      - jobs
      - registry_entry
      properties:
        jobs:
          type: integer
          format: int64
          description: Training jobs deleted (running ones are cancelled).
          minimum: 0
        model_versions:
          type: integer
          format: int64
          description: Model versions deleted.
          minimum: 0
        registry_entry:
          type: boolean
          description: Whether the active model was dropped from the in-memory registry.
        samples:
          type: integer
          format: int64
          description: Samples deleted.
          minimum: 0
        subject_id:
          type: string
    Format:
      type: string
      description: Output format of a generated walk.
      enum:
      - amc
      - bvh
      - ndjson
    GalleryImported:
      type: object
      description: What a bulk import stored.
      required:
      - imported
      - batches
      properties:
        batches:
          type: integer
          description: Transactions they were stored in (at most 256 subjects each).
          minimum: 0
        imported:
          type: integer
          description: Subjects created, each with its active version serving.
          minimum: 0
    GenerateBody:
      type: object
      description: What to generate.
      properties:
        cycles:
          type:
          - integer
          - 'null'
          format: int32
          description: Gait cycles, 1 to 50 (default 4).
          maximum: 50
          minimum: 1
        format:
          oneOf:
          - $ref: '#/components/schemas/Format'
            description: Output format (default `amc`; the `Accept` header may also choose).
          - type: 'null'
        method:
          oneOf:
          - $ref: '#/components/schemas/GenerationMethod'
            description: Generator (default `default`).
          - type: 'null'
        seed:
          type:
          - integer
          - 'null'
          format: int64
          description: |-
            Seed of the sampler (default 0): the same seed gives the same walk. At most 2^53 − 1,
            so every JSON client can write it exactly.
          maximum: 9007199254740991
          minimum: 0
        smooth:
          type:
          - boolean
          - 'null'
          description: |-
            Leave out the capture's frame-to-frame jitter of the arms, for smooth
            animation curves (default false: the walk wobbles as the subject's captures do).
      additionalProperties: false
    GenerationMethod:
      type: string
      description: Generator.
      enum:
      - default
      - paper
    Health:
      type: object
      description: Health status.
      required:
      - status
      properties:
        registry_models:
          type:
          - integer
          - 'null'
          description: Subjects with an active model (readiness only).
          minimum: 0
        status:
          type: string
          description: '`ok` or `unavailable`.'
    IdentifyView:
      type: object
      description: Who the walk belongs to.
      required:
      - decision
      - threshold
      - candidates
      - quality
      - gallery_size
      properties:
        candidates:
          type: array
          items:
            $ref: '#/components/schemas/CandidateView'
          description: Best first, one per subject.
        decision:
          $ref: '#/components/schemas/DecisionView'
        gallery_size:
          type: integer
          description: Subjects with a model.
          minimum: 0
        pipeline:
          type:
          - string
          - 'null'
          description: Pipeline of the models.
        quality:
          $ref: '#/components/schemas/QualityView'
        reason:
          oneOf:
          - $ref: '#/components/schemas/ReasonView'
          - type: 'null'
        subject_id:
          type:
          - string
          - 'null'
          description: The matched subject.
        threshold:
          type: number
          format: double
          description: The threshold applied.
    Imported:
      type: object
      description: The subject an import created.
      required:
      - subject_id
      properties:
        subject_id:
          type: string
    JobView:
      type: object
      description: A training job.
      required:
      - id
      - subject_id
      - state
      - progress
      - created_at
      - updated_at
      - warnings
      properties:
        created_at:
          type: string
          format: date-time
        error:
          type:
          - string
          - 'null'
          description: Why it failed.
        id:
          type: string
        model_version:
          type:
          - integer
          - 'null'
          format: int64
          description: The version produced (and activated) on success.
        progress:
          type: number
          format: double
          description: 0 to 1.
        state:
          type: string
          description: '`queued`, `running`, `succeeded`, `failed` or `cancelled`.'
        subject_id:
          type: string
        updated_at:
          type: string
          format: date-time
        warnings:
          type: array
          items:
            type: object
          description: |-
            On success, the enrollment warnings of the version produced (`code`: `broad_model`,
            `walk_mismatch` or `little_steady_walking`; `message`; the `sample` concerned, if one);
            the version's `enrollment` holds the whole report.
    KeyCreated:
      allOf:
      - $ref: '#/components/schemas/KeyView'
      - type: object
        properties:
          key:
            type:
            - string
            - 'null'
            description: |-
              The secret: send as `Authorization: Bearer <key>`. Absent when an Idempotency-Key
              replays the creation: the secret is never kept.
      description: 'A new key: `key` is shown this once and stored only as a hash.'
    KeyList:
      type: object
      required:
      - keys
      properties:
        keys:
          type: array
          items:
            $ref: '#/components/schemas/KeyView'
    KeyView:
      type: object
      description: A key's description (never its secret).
      required:
      - id
      - name
      - scopes
      - created_at
      properties:
        created_at:
          type: string
          format: date-time
        expires_at:
          type:
          - string
          - 'null'
          format: date-time
          description: When the key stops working (after a rotation).
        id:
          type: string
        name:
          type: string
        revoked_at:
          type:
          - string
          - 'null'
          format: date-time
        scopes:
          type: array
          items:
            $ref: '#/components/schemas/Scope'
    ModelList:
      type: object
      required:
      - models
      properties:
        active_version:
          type:
          - integer
          - 'null'
          format: int64
        models:
          type: array
          items:
            $ref: '#/components/schemas/ModelView'
    ModelView:
      type: object
      description: One immutable model version.
      required:
      - subject_id
      - version
      - active
      - created_at
      - pipeline
      - sample_ids
      - fit_report
      properties:
        active:
          type: boolean
          description: Whether this version serves.
        created_at:
          type: string
          format: date-time
        enrollment:
          type:
          - object
          - 'null'
          description: |-
            What enrollment modelled and found: `frame_rate_hz`; `steady_walking_only`; `samples`,
            per sample its `name` (sample id), `frames`, `kept` ranges and `dropped` ranges with a
            `reason` (`standing`, `backward`, `sideways`, `turning`, `irregular`, `short_stretch`),
            frames `start` to `end` (exclusive, 0-based), `kept_s` and `dropped_s`; and `warnings`
            (`code`: `broad_model`, `walk_mismatch` or `little_steady_walking`; `message`; the
            `sample` concerned, if one). Absent for versions trained before reports existed.
        fit_report:
          type: object
          description: The EM fit report.
        pipeline:
          type: string
          description: Feature extraction and HMM settings that produced it.
        sample_ids:
          type: array
          items:
            type: string
          description: Samples it was trained on.
        subject_id:
          type: string
        version:
          type: integer
          format: int64
    NewKeyBody:
      type: object
      required:
      - name
      - scopes
      properties:
        name:
          type: string
          description: A label for the key's holder.
          maxLength: 100
          minLength: 1
        scopes:
          type: array
          items:
            $ref: '#/components/schemas/Scope'
          description: 'Scopes: `admin`, `enroll`, `identify`, `generate`, `read`.'
          minItems: 1
      additionalProperties: false
    NewSubjectBody:
      type: object
      description: A subject to enroll.
      required:
      - id
      - display_name
      - consent_ref
      properties:
        consent_ref:
          type: string
          description: Reference to the consent record held by the operator.
          maxLength: 200
          minLength: 1
        display_name:
          type: string
          description: Display name.
          maxLength: 200
          minLength: 1
        id:
          type: string
          description: 'Caller-chosen id: 1 to 64 of `A-Z a-z 0-9 . _ -`.'
          maxLength: 64
          minLength: 1
          pattern: ^[A-Za-z0-9._-]{1,64}$
        retain_until:
          type:
          - string
          - 'null'
          format: date
          description: Date after which the subject is erased automatically.
      additionalProperties: false
    Problem:
      type: object
      description: A problem document (RFC 9457) with gaitkeeper's extension members.
      required:
      - type
      - title
      - status
      properties:
        code:
          type:
          - string
          - 'null'
          description: Stable code of an upload error or quality-gate failure, e.g. `unknown-bone`, `too-short`.
        column:
          type:
          - integer
          - 'null'
          description: 1-based column of an upload error.
          minimum: 0
        detail:
          type:
          - string
          - 'null'
          description: What happened this time.
        field:
          type:
          - string
          - 'null'
          description: The field or upload part at fault.
        imported:
          type:
          - integer
          - 'null'
          description: Bundles a stopped bulk import had stored before the failing item's batch.
          minimum: 0
        instance:
          type:
          - string
          - 'null'
          description: The request path.
        item:
          type:
          - integer
          - 'null'
          description: The 0-based position of the bundle a bulk import stopped at.
          minimum: 0
        line:
          type:
          - integer
          - 'null'
          description: 1-based line of an upload error (0 = the whole input).
          minimum: 0
        request_id:
          type:
          - string
          - 'null'
          description: The request id (also in the `x-request-id` header).
        required_scope:
          type:
          - string
          - 'null'
          description: Scope the key lacks.
        retry_after_s:
          type:
          - integer
          - 'null'
          format: int64
          description: Seconds to wait (also in `Retry-After`).
          minimum: 0
        status:
          type: integer
          format: int32
          description: HTTP status.
          minimum: 0
        title:
          type: string
          description: Short summary of the type.
        type:
          type: string
          description: Stable identifier of the problem type, e.g. `urn:gaitkeeper:problem:not-found`.
    Quality:
      type: object
      description: What the service thinks of an uploaded walk.
      required:
      - frames
      - duration_s
      - frame_rate_hz
      - channels
      - layout_ok
      - warnings
      properties:
        channels:
          type: integer
          description: Joint-angle channels in the walk.
          minimum: 0
        duration_s:
          type: number
          format: double
          description: Duration in seconds at the assumed frame rate.
        frame_rate_hz:
          type: number
          format: double
          description: The frame rate assumed.
        frames:
          type: integer
          description: Frames read.
          minimum: 0
        layout_ok:
          type: boolean
          description: Whether the channels match the subject's other samples (or the model's).
        warnings:
          type: array
          items:
            type: string
          description: What the reader accepted but the caller should know.
    QualityView:
      type: object
      description: The input-quality gate, separate from the match threshold.
      required:
      - frames
      - duration_s
      - speed_m_s
      - passed
      - issues
      properties:
        duration_s:
          type: number
          format: double
        frames:
          type: integer
          minimum: 0
        issues:
          type: array
          items:
            type: string
        passed:
          type: boolean
        speed_m_s:
          type: number
          format: double
    ReasonView:
      type: string
      description: Why the decision is unknown.
      enum:
      - below_threshold
      - quality
      - empty_gallery
    RejectedFile:
      type: object
      description: A file that was not stored, and why.
      required:
      - file_name
      - problem
      properties:
        file_name:
          type: string
        problem:
          $ref: '#/components/schemas/Problem'
    SampleList:
      type: object
      required:
      - samples
      properties:
        samples:
          type: array
          items:
            $ref: '#/components/schemas/SampleView'
    SampleView:
      type: object
      description: A stored sample and its quality report.
      required:
      - id
      - subject_id
      - created_at
      - frames
      - quality
      properties:
        created_at:
          type: string
          format: date-time
        file_name:
          type:
          - string
          - 'null'
          description: The uploaded file's name (uploads only).
        frames:
          type: integer
          format: int64
        id:
          type: string
        quality:
          $ref: '#/components/schemas/Quality'
        subject_id:
          type: string
    Scope:
      type: string
      description: What a key may do.
      enum:
      - admin
      - enroll
      - identify
      - generate
      - read
    SubjectList:
      type: object
      description: One page of subjects.
      required:
      - subjects
      properties:
        next_cursor:
          type:
          - string
          - 'null'
          description: Pass as `cursor` for the next page; absent on the last page.
        subjects:
          type: array
          items:
            $ref: '#/components/schemas/SubjectView'
    SubjectView:
      type: object
      description: An enrolled subject.
      required:
      - id
      - display_name
      - consent_ref
      - created_at
      - samples
      - has_skeleton
      properties:
        active_version:
          type:
          - integer
          - 'null'
          format: int64
          description: The model version that serves, when trained.
        consent_ref:
          type: string
        created_at:
          type: string
          format: date-time
        display_name:
          type: string
        has_skeleton:
          type: boolean
          description: Whether a skeleton is stored (AMC-only uploads possible).
        id:
          type: string
        retain_until:
          type:
          - string
          - 'null'
          format: date
        samples:
          type: integer
          format: int64
          description: Stored samples.
    UploadResult:
      type: object
      description: Per-file results of an upload.
      required:
      - samples
      - rejected
      properties:
        rejected:
          type: array
          items:
            $ref: '#/components/schemas/RejectedFile'
          description: Files refused.
        samples:
          type: array
          items:
            $ref: '#/components/schemas/SampleView'
          description: Files stored as samples.
    VerifyView:
      type: object
      description: Whether the walk is the claimed subject's.
      required:
      - accepted
      - candidate
      - threshold
      - quality
      - pipeline
      properties:
        accepted:
          type: boolean
        candidate:
          $ref: '#/components/schemas/CandidateView'
        pipeline:
          type: string
        quality:
          $ref: '#/components/schemas/QualityView'
        threshold:
          type: number
          format: double
    WalkForm:
      type: object
      description: The multipart form of a walk upload, for the API description.
      properties:
        amc:
          type:
          - string
          - 'null'
          format: binary
          description: |-
            The AMC motion (plain or gzip). Sample uploads may repeat this part. A BVH is also taken
            here (recognised by its `HIERARCHY` start).
        asf:
          type:
          - string
          - 'null'
          format: binary
          description: |-
            The ASF skeleton (plain or gzip). Optional when the subject has a stored skeleton, and
            not needed with a BVH walk.
        bvh:
          type:
          - string
          - 'null'
          format: binary
          description: |-
            A BVH walk (plain or gzip), which carries its own skeleton, instead of `asf` + `amc`.
            Sample uploads may repeat this part.
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: An API key made by `gaitkeeper keys create` or `POST /v1/keys`
tags:
- name: subjects
  description: 'Enrolled people: consent, retention, erasure'
- name: samples
  description: Uploaded walks with quality reports
- name: training
  description: Training jobs
- name: models
  description: Immutable model versions
- name: recognition
  description: Identify and verify
- name: generation
  description: Walks in a subject's style
- name: bundles
  description: Portable export and import
- name: admin
  description: API keys and the audit trail
- name: operations
  description: Health, metrics
