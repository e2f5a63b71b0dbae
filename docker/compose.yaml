# docker compose -f docker/compose.yaml up --build   (untested here: no container engine)
services:
  mmplan:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: mmplan:0.1.0
    ports:
      - "8000:8000"
    environment:
      MMPLAN_WORKERS: "2"
      MMPLAN_QUEUE_SIZE: "8"
      MMPLAN_MAX_SOLVE_TIME_S: "120"
      MMPLAN_LOG_LEVEL: "info"
    restart: unless-stopped
    stop_grace_period: 20s
