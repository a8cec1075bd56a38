# segscale daemon image: Debian 12, two stages, the same setup script the README uses.
#   docker build -f deploy/Dockerfile -t segscale .
#   docker run -d -p 8080:8080 -v segscale-data:/var/lib/segscale segscale
# Every RUN step is one of the repository's own scripts, so what CI runs (the setup script, the
# install rules and tests/deploy/image_steps_test.sh) is what builds this image.

FROM debian:12 AS build
WORKDIR /src
COPY . .
# Build and install; the unit tests run here so a broken build never becomes an image.
RUN bash deploy/setup.sh \
 && ctest --test-dir build -L unit --output-on-failure -j"$(nproc)" \
 && cmake --install build --prefix /opt/segscale

FROM debian:12-slim AS runtime
COPY deploy/setup.sh /opt/segscale-setup/deploy/setup.sh
RUN SEGSCALE_RUNTIME=1 bash /opt/segscale-setup/deploy/setup.sh \
 && rm -rf /var/lib/apt/lists/* /opt/segscale-setup \
 && useradd --system --uid 10001 --home-dir /var/lib/segscale --shell /usr/sbin/nologin segscale \
 && mkdir -p /var/lib/segscale && chown segscale:segscale /var/lib/segscale
COPY --from=build /opt/segscale /opt/segscale
ENV PATH=/opt/segscale/bin:$PATH \
    SEGSCALE_LISTEN=0.0.0.0:8080 \
    SEGSCALE_DATA=/var/lib/segscale \
    SEGSCALE_WORKERS=2 \
    SEGSCALE_THREADS_PER_JOB=1 \
    OMP_WAIT_POLICY=PASSIVE
USER segscale
WORKDIR /var/lib/segscale
VOLUME ["/var/lib/segscale"]
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 \
  CMD curl -fsS http://127.0.0.1:8080/v1/health || exit 1
# SIGTERM stops the daemon cleanly: running dem jobs snapshot and resume on the next start.
STOPSIGNAL SIGTERM
ENTRYPOINT ["segscale"]
CMD ["serve"]
