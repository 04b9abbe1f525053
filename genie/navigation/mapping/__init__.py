"""What the navigator remembers of the world (the local map) and the route it plans over it."""

from genie.navigation.mapping.local_map import LocalMap
from genie.navigation.mapping.route import Route, RouteConfig, RoutePlanner

__all__ = ["LocalMap", "Route", "RouteConfig", "RoutePlanner"]
