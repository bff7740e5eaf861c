# docker compose -f docker/compose.yaml up --build
services:
  otquad:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: otquad:latest
    ports:
      - "8080:8080"
    environment:
      OTQUAD_WORKERS: "2"
      OTQUAD_MAX_UPLOAD_MB: "64"
      OTQUAD_JOB_TIMEOUT_S: "600"
      OTQUAD_DRAIN_TIMEOUT_S: "20"
      # OTQUAD_API_KEYS: /run/secrets/otquad_api_keys
      # OTQUAD_CORS_ORIGIN: https://app.example
    volumes:
      - otquad-data:/data
    # SIGTERM drain budget (OTQUAD_DRAIN_TIMEOUT_S) plus a margin.
    stop_grace_period: 30s
    read_only: true
    tmpfs:
      - /tmp
    deploy:
      resources:
        limits:
          memory: 4g
    restart: unless-stopped
volumes:
  otquad-data:
