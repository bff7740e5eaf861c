# otquad-server image: build on bookworm with the project's dependency script, run on a slim
# bookworm with only the shared libraries (`scripts/install-deps.sh --runtime`).
#   docker build -f docker/Dockerfile -t otquad .
#   docker run -p 8080:8080 -v otquad-data:/data otquad
FROM debian:bookworm AS build
COPY scripts/install-deps.sh /tmp/install-deps.sh
RUN /tmp/install-deps.sh && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DOTQUAD_BUILD_TESTS=OFF -DOTQUAD_BUILD_BENCH=OFF \
 && cmake --build /build --target otquad-server otquad \
 && install -D -m 0755 /build/server/otquad-server /out/otquad-server \
 && install -D -m 0755 /build/cli/otquad /out/otquad

FROM debian:bookworm-slim AS runtime
COPY scripts/install-deps.sh /tmp/install-deps.sh
RUN /tmp/install-deps.sh --runtime && rm -rf /var/lib/apt/lists/* /tmp/install-deps.sh \
 && useradd --system --uid 10001 --home-dir /data --shell /usr/sbin/nologin otquad \
 && mkdir -p /data && chown otquad:otquad /data
COPY --from=build /out/ /usr/local/bin/
USER otquad
VOLUME ["/data"]
EXPOSE 8080
# glibc's malloc asks for transparent huge pages: page faults on freshly allocated Cholesky
# factors were the cost (aphrodite_sub_221k's first conformal factorisation: 29.7k -> 947 faults,
# 0.88 -> 0.78 s CPU; face_modelled_sub_103k's OT 3.21 -> 3.01 s).
ENV OTQUAD_LISTEN=0.0.0.0:8080 \
    OTQUAD_DATA_DIR=/data \
    GLIBC_TUNABLES=glibc.malloc.hugetlb=1
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s \
  CMD ["curl", "-fsS", "http://127.0.0.1:8080/healthz"]
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/otquad-server"]
