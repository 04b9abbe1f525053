# GeNIE Mission Control: the server + Postgres 16.
#   docker compose -f docker/compose.yaml up --build
# then open http://localhost:8080. See docker/README.md.
name: genie

services:
  db:
    image: postgres:16
    environment:
      POSTGRES_USER: genie
      POSTGRES_PASSWORD: genie
      POSTGRES_DB: genie
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U genie -d genie"]
      interval: 5s
      timeout: 5s
      retries: 12
      start_period: 10s
    restart: unless-stopped

  server:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: genie-mission-control:latest
    depends_on:
      db:
        condition: service_healthy
    environment:
      GENIE_DATABASE_URL: postgresql+psycopg://genie:genie@db:5432/genie
      # Optional, passed through from your shell and left unset when it isn't set there:
      # GENIE_ROVER_URL unset = the built-in simulator rover; for an Earth Rovers SDK running on the
      # host use GENIE_ROVER_URL=http://host.docker.internal:8000.
      GENIE_ROVER_URL:
      GENIE_TOKEN:
      GENIE_SAMTP_CHECKPOINT:
    extra_hosts:
      - "host.docker.internal:host-gateway"
    ports:
      - "8080:8080"   # mission control
      - "9090:9090"   # Rerun web viewer
      - "9876:9876"   # Rerun gRPC stream (the viewer connects to it)
    volumes:
      - genie-data:/app/data
    restart: unless-stopped

volumes:
  pgdata:
  genie-data:
