# Two gaitkeeper replicas over one PostgreSQL (README: Service > Scale-out).
#   GAITKEEPER_ADMIN_KEY=gk_admin_<64 hex> docker compose up --build
# Replica A answers on localhost:8081, replica B on localhost:8082; put any HTTP load balancer in
# front of both. Changes made through one replica reach the other within a second (PostgreSQL
# LISTEN/NOTIFY); a training job runs on exactly one replica and moves to the other if its
# replica dies (lease GAITKEEPER_JOB_LEASE_S) or is stopped (handed back at once). Both start
# together safely: migrations, the bootstrap admin key (64 hex digits) and the bundle signing key
# (made once, stored in the database) are race-free. Settings that must agree across replicas
# are listed in the README (Scale-out, operators' notes).
services:
  postgres:
    image: postgres:15
    environment:
      POSTGRES_USER: gaitkeeper
      POSTGRES_PASSWORD: gaitkeeper
      POSTGRES_DB: gaitkeeper
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U gaitkeeper -d gaitkeeper"]
      interval: 5s
      timeout: 3s
      retries: 20

  replica-a: &replica
    build: .
    image: gaitkeeper
    command: ["serve"]
    environment: &replica-env
      DATABASE_URL: postgres://gaitkeeper:gaitkeeper@postgres:5432/gaitkeeper
      GAITKEEPER_ADMIN_KEY: ${GAITKEEPER_ADMIN_KEY:?set GAITKEEPER_ADMIN_KEY=gk_admin_<64 hex>}
      GAITKEEPER_BIND: 0.0.0.0:8080
      GAITKEEPER_LOG_FORMAT: json
      GAITKEEPER_JOB_LEASE_S: "30"
    depends_on:
      postgres:
        condition: service_healthy
    ports:
      - "8081:8080"
    restart: unless-stopped

  replica-b:
    <<: *replica
    environment:
      <<: *replica-env
    ports:
      - "8082:8080"

volumes:
  pgdata:
