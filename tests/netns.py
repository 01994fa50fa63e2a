"""Network namespaces for multi-machine tests: a bridge in a hub namespace, one veth per "machine".

Addresses only from 198.18.0.0/15 (reserved for network benchmarking, RFC
2544), no default route, everything removed by :meth:`Lab.close` (deleting a
namespace deletes its veth end).  Needs root, ``ip`` (iproute2) and, for the
faults, ``nft`` (nftables).  ``tc netem`` would add delay, but this kernel has
no netem qdisc ("Specified qdisc kind is unknown"), so faults are loss and
cuts only.
"""
import os
import shutil
import subprocess

SUBNET_PREFIX = "198.18.0."


def missing_requirements():
    """Why the namespaces cannot be made here ("" when they can)."""
    if os.geteuid() != 0:
        return "needs root (ip netns add)"
    for tool in ("ip", "nft"):
        if shutil.which(tool) is None:
            return f"needs {tool!r} (apt-get install {'iproute2' if tool == 'ip' else 'nftables'})"
    return ""


def sh(*cmd, check=True):
    """Run a command; returns the CompletedProcess (stderr in the error on failure)."""
    proc = subprocess.run(list(cmd), capture_output=True, text=True, timeout=30)
    if check and proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: {proc.stderr.strip()}")
    return proc


class Lab:
    """``names`` machines on one bridged /24; machine k has address 198.18.0.(k+1).

    Parameters
    ----------
    names : sequence of str
        Machine names (short: they become parts of namespace names).
    tag : str
        Unique suffix (e.g. the pid) so concurrent test runs do not collide.
    """

    def __init__(self, names, tag):
        self.tag = str(tag)
        self.hub = f"ipbhub{self.tag}"
        self.ns = {name: f"ipb{name}{self.tag}" for name in names}
        self.address = {name: f"{SUBNET_PREFIX}{k + 1}" for k, name in enumerate(names)}
        self._made = []

    def open(self):
        try:
            sh("ip", "netns", "add", self.hub)
            self._made.append(self.hub)
            sh("ip", "-n", self.hub, "link", "add", "br0", "type", "bridge")
            sh("ip", "-n", self.hub, "link", "set", "br0", "up")
            for k, (name, ns) in enumerate(self.ns.items()):
                sh("ip", "netns", "add", ns)
                self._made.append(ns)
                port = f"p{k}"
                sh("ip", "-n", self.hub, "link", "add", port, "type", "veth", "peer", "name", "eth0",
                   "netns", ns)
                sh("ip", "-n", self.hub, "link", "set", port, "master", "br0", "up")
                sh("ip", "-n", ns, "addr", "add", f"{self.address[name]}/24", "dev", "eth0")
                sh("ip", "-n", ns, "link", "set", "eth0", "up")
                sh("ip", "-n", ns, "link", "set", "lo", "up")
        except BaseException:
            self.close()
            raise
        return self

    def close(self):
        """Delete every namespace made (their veths go with them); never raises."""
        for ns in reversed(self._made):
            sh("ip", "netns", "del", ns, check=False)
        self._made = []

    def __enter__(self):
        return self.open()

    def __exit__(self, *exc):
        self.close()

    def prefix(self, name):
        """Command prefix that runs a program inside machine ``name``."""
        return ["ip", "netns", "exec", self.ns[name]]

    def routes(self, name):
        return sh(*self.prefix(name), "ip", "route", "show").stdout

    # --- faults (nftables inside the machine's namespace) -------------------
    def nft(self, name, script):
        """Load an nft ``script`` (text) into machine ``name``."""
        proc = subprocess.run([*self.prefix(name), "nft", "-f", "-"], input=script, capture_output=True,
                              text=True, timeout=30)
        if proc.returncode != 0:
            raise RuntimeError(f"nft in {name}: {proc.stderr.strip()}")

    def random_loss(self, name, percent):
        """Drop ``percent`` % of the packets in and out of machine ``name`` at random."""
        self.nft(name, f"""table inet ipb_fault {{
  chain in {{ type filter hook input priority 0; numgen random mod 100 < {int(percent)} drop; }}
  chain out {{ type filter hook output priority 0; numgen random mod 100 < {int(percent)} drop; }}
}}
""")

    def cut(self, name, peer):
        """Drop every packet between machine ``name`` and machine ``peer`` (a cable pulled)."""
        addr = self.address[peer]
        self.nft(name, f"""table inet ipb_fault {{
  chain in {{ type filter hook input priority 0; ip saddr {addr} drop; }}
  chain out {{ type filter hook output priority 0; ip daddr {addr} drop; }}
}}
""")

    def heal(self, name):
        """Remove the faults of machine ``name``."""
        sh(*self.prefix(name), "nft", "delete", "table", "inet", "ipb_fault", check=False)

    def netem_error(self, name):
        """stderr of adding a netem delay in ``name`` ("" if the kernel supports it; then removed)."""
        proc = sh(*self.prefix(name), "tc", "qdisc", "add", "dev", "eth0", "root", "netem", "delay", "5ms",
                  check=False) if shutil.which("tc") else None
        if proc is None:
            return "no tc"
        if proc.returncode == 0:
            sh(*self.prefix(name), "tc", "qdisc", "del", "dev", "eth0", "root", check=False)
            return ""
        return proc.stderr.strip()
