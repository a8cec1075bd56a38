# docker compose -f deploy/compose.yaml up -d --build
# One daemon with its data in a named volume; the API on the host's loopback only.
services:
  segscale:
    build:
      context: ..
      dockerfile: deploy/Dockerfile
    image: segscale:latest
    restart: unless-stopped
    ports:
      - "127.0.0.1:8080:8080"
    environment:
      SEGSCALE_WORKERS: "2"
      SEGSCALE_THREADS_PER_JOB: "1"
      # With a token, every route but /v1/health needs "Authorization: Bearer <token>":
      # SEGSCALE_TOKEN_FILE: /run/secrets/segscale_token
    volumes:
      - segscale-data:/var/lib/segscale
    # secrets: [segscale_token]
    stop_grace_period: 30s
    read_only: true
    tmpfs:
      - /tmp
    security_opt:
      - no-new-privileges:true
    cap_drop: [ALL]

volumes:
  segscale-data:

# secrets:
#   segscale_token:
#     file: ./token
