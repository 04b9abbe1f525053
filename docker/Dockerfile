# GeNIE Mission Control server image.
# Build from the repository root:  docker build -f docker/Dockerfile -t genie-mission-control .
# (docker/compose.yaml does this for you.)
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /app

# Dependencies first, read from pyproject.toml, so that code edits don't reinstall numpy/opencv/sklearn.
COPY pyproject.toml ./
RUN python -c "import subprocess, sys, tomllib; \
deps = tomllib.load(open('pyproject.toml', 'rb'))['project']['dependencies']; \
subprocess.check_call([sys.executable, '-m', 'pip', 'install', *deps])"

# The repository (filtered by .dockerignore). Kept at /app: the backend serves frontend/ from here and
# bundled missions/sim scenarios are read relative to it.
COPY . .
# Editable: the server finds frontend/, missions/ and the sim scenarios next to its code, in /app.
RUN pip install --no-deps -e . \
    && useradd --create-home --uid 1000 genie \
    && mkdir -p /app/data \
    && chown -R genie:genie /app/data

USER genie
# 8080 mission control; 9090 the Rerun web viewer; 9876 its gRPC stream
EXPOSE 8080 9090 9876
VOLUME ["/app/data"]

# `genie serve` (mission control + built-in simulator rover unless GENIE_ROVER_URL is set).
CMD ["genie", "serve", "--host", "0.0.0.0", "--port", "8080"]
