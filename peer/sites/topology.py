"""The emulated sites: who sits where, with which address, in which network namespace.

S sites, each its own LAN segment (a bridge in its own namespace, its own multicast) with N
robots and one site router; the routers also sit on a backbone segment (another bridge);
the sim has one point-to-point link to each site router, so that a cut of the backbone
leaves every site its cameras. Robots are ``r1``..``r{S*N}``, site k holding the k-th block
of N; routers are ``site1``..``siteS`` (their fleet member ids with ``--secure``).

    site k LAN   10.80.k.0/24   robot j of the site .j, the router .254 (interface lan0)
    backbone     10.78.0.0/24   router k .k (interface bb0)
    sim link k   10.79.k.0/24   router .1 (sim0), sim .2 (site<k>)

Pure data: no process is started and no command run here (netns.py does that).
"""

from __future__ import annotations

from dataclasses import dataclass

ROUTER_PORT = 7447
MAX_SITES = 8
MAX_ROBOTS_PER_SITE = 8


@dataclass(frozen=True)
class Sites:
    sites: int = 3
    robots_per_site: int = 4
    # Every namespace's name starts with this (teardown removes what carries it).
    prefix: str = "swsite"
    port: int = ROUTER_PORT

    def __post_init__(self) -> None:
        if not 1 <= self.sites <= MAX_SITES:
            raise ValueError(f"sites: 1..{MAX_SITES}, got {self.sites}")
        if not 1 <= self.robots_per_site <= MAX_ROBOTS_PER_SITE:
            raise ValueError(f"robots per site: 1..{MAX_ROBOTS_PER_SITE}, got "
                             f"{self.robots_per_site}")
        if not self.prefix.replace("-", "").isalnum() or len(self.prefix) > 10:
            raise ValueError(f"prefix {self.prefix!r}: letters, digits, '-', at most 10")

    # -- who
    @property
    def site_ids(self) -> list[int]:
        return list(range(1, self.sites + 1))

    @property
    def robots(self) -> list[str]:
        return [r for k in self.site_ids for r in self.robots_of(k)]

    def robots_of(self, k: int) -> list[str]:
        n = self.robots_per_site
        return [f"r{(k - 1) * n + j}" for j in range(1, n + 1)]

    def site_of(self, robot: str) -> int:
        i = int(robot[1:]) - 1
        if robot[:1] != "r" or not 0 <= i < self.sites * self.robots_per_site:
            raise KeyError(robot)
        return i // self.robots_per_site + 1

    def router(self, k: int) -> str:
        return f"site{k}"

    @property
    def routers(self) -> list[str]:
        return [self.router(k) for k in self.site_ids]

    # -- where
    def ns(self, what: str) -> str:
        """Namespace of a robot (``r3``), a router (``site2``), ``sim``, a LAN bridge
        (``lan2``) or the backbone bridge (``bb``)."""
        return f"{self.prefix}-{what}"

    def robot_ip(self, robot: str) -> str:
        k = self.site_of(robot)
        return f"10.80.{k}.{self.robots_of(k).index(robot) + 1}"

    def router_lan_ip(self, k: int) -> str:
        return f"10.80.{k}.254"

    def router_bb_ip(self, k: int) -> str:
        return f"10.78.0.{k}"

    def router_sim_ip(self, k: int) -> str:
        return f"10.79.{k}.1"

    def sim_ip(self, k: int) -> str:
        return f"10.79.{k}.2"

    @property
    def all_ips(self) -> list[str]:
        """Every address of the topology (the SANs of a secure fleet's certificates)."""
        out = [self.robot_ip(r) for r in self.robots]
        for k in self.site_ids:
            out += [self.router_lan_ip(k), self.router_bb_ip(k), self.router_sim_ip(k),
                    self.sim_ip(k)]
        return out

    def endpoint(self, ip: str, scheme: str = "tcp") -> str:
        return f"{scheme}/{ip}:{self.port}"
