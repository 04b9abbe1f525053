"""The HTTP API: routes, their dependencies (auth, sessions), the request guard, error bodies, pages."""
