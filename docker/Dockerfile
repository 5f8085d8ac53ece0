# syntax=docker/dockerfile:1
# sigparam-server image (issue 6). Build from the repository root:
#   docker build -f docker/Dockerfile -t sigparam-server .
# The builder runs exactly the scripts CI runs (scripts/install-deps.sh, scripts/build.sh); the
# runtime stage holds the two binaries, the client SDK library they link and the Debian runtime
# libraries found with `ldd` + `dpkg -S` on the built binaries (docs/DEPLOY.md, "Docker").

# ---------------------------------------------------------------------------- builder
FROM debian:bookworm AS builder
WORKDIR /src
COPY . /src
RUN scripts/install-deps.sh
RUN BUILD_DIR=/src/build-image scripts/build.sh -DSIGPARAM_BUILD_TESTS=OFF -DSIGPARAM_BUILD_BENCH=OFF
RUN mkdir -p /out/bin /out/lib \
 && cp build-image/server/sigparam-server build-image/sigparam /out/bin/ \
 && cp -P build-image/client/libsigparam_client.so* /out/lib/

# ---------------------------------------------------------------------------- runtime
FROM debian:bookworm-slim
# Runtime packages of sigparam-server and sigparam on bookworm: `ldd` of both binaries, `dpkg -S` of
# every library (tests/deploy/deploy_test.py checks that this list covers them when the host is
# bookworm). libc6, libstdc++6, libgcc-s1 are already in the base image.
#   gRPC/protobuf: libgrpc++1.51 libgrpc29 libprotobuf32 libabsl20220623 libc-ares2 libre2-9 libssl3
#   store, images, meshes: libsqlite3-0 libpng16-16 libjpeg62-turbo zlib1g libtinygltf2d libstb0
#   libmeshoptimizer2d
#   (draco is linked statically: core/CMakeLists.txt)
#   logging, metrics: libspdlog1.10 libfmt9 libprometheus-cpp-core1.0 libprometheus-cpp-pull1.0 libcivetweb1
#   PostgreSQL client (--store postgres://): libpqxx-6.4 libpq5 and what libpq links (Kerberos/GSSAPI,
#   LDAP, SASL, GnuTLS): libgssapi-krb5-2 libkrb5-3 libk5crypto3 libkrb5support0 libcom-err2
#   libkeyutils1 libldap-2.5-0 libsasl2-2 libgnutls30 libp11-kit0 libidn2-0 libunistring2 libtasn1-6
#   libnettle8 libhogweed6 libgmp10 libffi8
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      libgrpc++1.51 libgrpc29 libprotobuf32 libabsl20220623 libc-ares2 libre2-9 libssl3 \
      libsqlite3-0 libpng16-16 libjpeg62-turbo zlib1g libtinygltf2d libstb0 libmeshoptimizer2d \
      libspdlog1.10 libfmt9 libprometheus-cpp-core1.0 libprometheus-cpp-pull1.0 libcivetweb1 \
      libpqxx-6.4 libpq5 libgssapi-krb5-2 libkrb5-3 libk5crypto3 libkrb5support0 libcom-err2 \
      libkeyutils1 libldap-2.5-0 libsasl2-2 libgnutls30 libp11-kit0 libidn2-0 libunistring2 libtasn1-6 \
      libnettle8 libhogweed6 libgmp10 libffi8 \
 && rm -rf /var/lib/apt/lists/*
COPY --from=builder /out/bin/ /usr/local/bin/
COPY --from=builder /out/lib/ /usr/local/lib/
RUN ldconfig \
 && groupadd --gid 10001 sigparam \
 && useradd --uid 10001 --gid 10001 --no-create-home --home-dir /data --shell /usr/sbin/nologin sigparam \
 && mkdir -p /data \
 && chown 10001:10001 /data
USER 10001:10001
WORKDIR /data
VOLUME ["/data"]
# 50051: gRPC (sigparam.v1, grpc.health.v1, reflection); 9090: Prometheus /metrics.
EXPOSE 50051 9090
# Exec form: sigparam-server is PID 1 and receives SIGTERM itself (it drains, then exits 0).
ENTRYPOINT ["/usr/local/bin/sigparam-server", "--listen", "0.0.0.0:50051", "--data-dir", "/data"]
# Defaults appended to the ENTRYPOINT; `docker run IMAGE <flags>`, compose `command:` and Kubernetes
# `args:` replace them.
CMD ["--metrics-port", "9090", "--drain-seconds", "30"]
STOPSIGNAL SIGTERM
HEALTHCHECK --interval=10s --timeout=5s --start-period=20s --retries=3 \
  CMD ["/usr/local/bin/sigparam", "health", "--server", "127.0.0.1:50051"]
