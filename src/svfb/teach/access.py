"""Who may talk to a console: the Host and Origin checks and the access token, as ASGI middleware.

A page on another site in the teacher's browser must not drive the console (the
``Origin`` check), a DNS-rebinding name must not read it (the ``Host`` check), and
once the console is reachable from other machines nobody without the token gets in.
The policy is separate from the console so that any server of svfb pages can reuse it.
"""

from __future__ import annotations

import ipaddress
import secrets
from dataclasses import dataclass, field
from http.cookies import SimpleCookie
from typing import Any
from urllib.parse import parse_qs

TOKEN_COOKIE = "svfb_token"
LOOPBACK_NAMES = frozenset({"127.0.0.1", "localhost", "::1"})


def is_loopback(host: str) -> bool:
    """Whether binding ``host`` keeps the console on this machine."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def is_wildcard(host: str) -> bool:
    return host in ("", "0.0.0.0", "::")


def new_token() -> str:
    return secrets.token_urlsafe(24)


@dataclass(frozen=True)
class AccessPolicy:
    """What a request must show to be served.

    Args:
        hosts: the names the ``Host`` header may give (without the port); empty accepts
            any name, which only a token-protected wildcard binding uses.
        token: when set, every request and WebSocket must carry it (query ``token``,
            the cookie the page gets, or ``Authorization: Bearer``), whoever sends it.
        command, pages: the command that printed the address and what it serves, as a
            refusal names them (another server of svfb pages names its own).
    """

    hosts: frozenset[str] = field(default_factory=lambda: LOOPBACK_NAMES)
    token: str | None = None
    command: str = "svfb teach"
    pages: str = "the console"

    @classmethod
    def for_binding(cls, host: str, token: str | None) -> AccessPolicy:
        """The policy for a server bound to ``host``; a non-loopback binding needs a token."""
        if not is_loopback(host) and not token:
            raise ValueError("a console bound beyond this machine needs an access token")
        if is_wildcard(host):
            return cls(frozenset(), token)
        names = {host.strip("[]")} | (LOOPBACK_NAMES if is_loopback(host) else set())
        return cls(frozenset(names), token)

    def refusal(self, scope: dict[str, Any]) -> tuple[int, str] | None:
        """(status, reason) when the request must be refused, else None."""
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        host = headers.get("host", "")
        if self.hosts and _host_name(host) not in self.hosts:
            return (
                403,
                f"unknown Host {host!r}: open {self.pages} by the address {self.command} printed",
            )
        origin = headers.get("origin")
        # Browsers send Origin with every WebSocket and every cross-site request; it must
        # be the console's own page. Scripts that send none are not a browser's victims.
        if origin is not None and origin not in (f"http://{host}", f"https://{host}"):
            return 403, f"requests from {origin!r} are not allowed: only {self.pages}'s own pages"
        if self.token is not None and not secrets.compare_digest(
            _presented_token(scope, headers).encode(), self.token.encode()
        ):
            return 401, f"{self.pages} needs its access token: open the link {self.command} printed"
        return None


def _host_name(host: str) -> str:
    if host.startswith("["):
        return host[1 : host.find("]")] if "]" in host else host
    return host.rsplit(":", 1)[0] if host.count(":") == 1 else host


def _presented_token(scope: dict[str, Any], headers: dict[str, str]) -> str:
    query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
    if query.get("token"):
        return query["token"][0]
    authorization = headers.get("authorization", "")
    if authorization.lower().startswith("bearer "):
        return authorization[7:].strip()
    cookie = SimpleCookie()
    try:
        cookie.load(headers.get("cookie", ""))
    except Exception:  # a malformed cookie header carries no token
        return ""
    morsel = cookie.get(TOKEN_COOKIE)
    return morsel.value if morsel is not None else ""


class GuardedApp:
    """ASGI middleware: refuses, before the app sees it, what :class:`AccessPolicy` refuses."""

    def __init__(self, app: Any, policy: AccessPolicy) -> None:
        self.app = app
        self.policy = policy

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] in ("http", "websocket"):
            refused = self.policy.refusal(scope)
            if refused is not None:
                status, reason = refused
                if scope["type"] == "websocket":
                    # Refusing before accepting: the server answers the handshake with 403.
                    await send({"type": "websocket.close", "code": 1008, "reason": reason})
                    return
                body = (reason + "\n").encode()
                await send(
                    {
                        "type": "http.response.start",
                        "status": status,
                        "headers": [
                            (b"content-type", b"text/plain; charset=utf-8"),
                            (b"content-length", str(len(body)).encode()),
                        ],
                    }
                )
                await send({"type": "http.response.body", "body": body})
                return
        await self.app(scope, receive, send)

    def url_path_for(self, *args: Any, **kwargs: Any) -> Any:
        return self.app.url_path_for(*args, **kwargs)
