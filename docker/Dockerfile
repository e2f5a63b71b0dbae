# mmplan's HTTP service. Build from the repository root:
#   docker build -f docker/Dockerfile -t mmplan .
# (untested here: the development machines have no container engine)
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    MMPLAN_HOST=0.0.0.0 \
    MMPLAN_PORT=8000

# A C compiler: the planner compiles its stage functions once per machine (solver/compiled.py).
RUN apt-get update && apt-get install -y --no-install-recommends gcc libc6-dev \
    && rm -rf /var/lib/apt/lists/*
RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin mmplan
WORKDIR /opt/mmplan

# Dependencies first (cached while only the code changes), then the package itself: the core
# and the service only (evaluation/, the report and its matplotlib stay out of the image).
COPY pyproject.toml README.md ./
COPY robots robots
COPY solver solver
COPY app app
RUN pip install .

USER mmplan
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/health', timeout=4).status != 200)"]
CMD ["mmplan", "serve"]
