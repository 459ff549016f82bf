"""A labgrid pool as a campaign target: 'labgrid:*' (every free place) or 'labgrid:a,b' (those places)."""

from __future__ import annotations

from ..errors import ConfigError

POOL_PREFIX = "labgrid:"


def is_pool(target: str) -> bool:
    """True for a labgrid target: labgrid:*, labgrid:PLACE or labgrid:a,b."""
    return isinstance(target, str) and target.startswith(POOL_PREFIX)


def pool_targets(targets: list) -> list:
    """The target axis with its labgrid entries made one pool: 'labgrid:*', or 'labgrid:a,b' (sorted)."""
    farm = [t for t in targets if is_pool(t)]
    if not farm:
        return list(targets)
    names = sorted({n.strip() for t in farm for n in t[len(POOL_PREFIX):].split(",") if n.strip()})
    if not names:
        raise ConfigError(f"campaign target {farm[0]!r} names no place", "write labgrid:* or labgrid:PLACE")
    pool = POOL_PREFIX + ("*" if "*" in names else ",".join(names))
    out = [t for t in targets if not is_pool(t)]
    return out + [pool]
