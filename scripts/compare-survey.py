#!/usr/bin/env python3
"""Flies the survey of mission/survey.moos twice on the bus and prints their table: ours
(moosdb-lite, uSimAUV, pGuideDCF, pSafetyEnvelope, pLogMCAP: the mission as it is) and, with
--ivp-bin, MOOS-IvP's pHelmIvP on the same box, rocks, seabed, start and speed (MOOS-IvP's
MOOSDB, uSimMarineV22, pMarinePIDV22, pNodeReporter, pObstacleMgr, uTimerScript, and our
pLogMCAP to record it).

Not a CI test: the helm needs MOOS-IvP built from its public source (moos-ivp/moos-ivp):
    ./build-moos.sh -m --with-proj=off && ./build-ivp.sh --nogui
then
    python3 scripts/compare-survey.py --ivp-bin ~/moos-ivp/bin --runs 3

The helm's mission is generated from mission/survey.moos (helm.moos and helm.bhv in --out):
BHV_Waypoint with pGuideDCF's lawnmower (without its altitude=4), lead 5, lead_damper 1,
capture_radius 2 (pGuideDCF's) and slip_radius 10 (a lane's end missed by the avoidance counts
as reached, as MOOS-IvP's users set it) at uSimAUV's top speed
(3 kt, the speed pGuideDCF cruises at); BHV_ConstantDepth at the depth 4 m above the box's
mean seabed (constant altitude is not a MOOS-IvP behaviour) with BHV_MinAltitudeX (2 m) and
BHV_MaxDepth (25 m); BHV_PeriodicSurface (period 150 s, 30 s at most at the surface, up at
1 m/s) with uTimerScript posting GPS_UPDATE_RECEIVED once TIME_AT_SURFACE > 2, as s4_delta's
does; BHV_AvoidObstacleV24 (m34_bo_alpha's settings) through pObstacleMgr given every rock
as a polygon (circles as the 16-gons around them, every rock full height: MOOS-IvP's
obstacles have no top);
BHV_OpRegion on pSafetyEnvelope's region and limits; at the pattern's end RETURN=true (an
endflag, as in s4_delta) and a BHV_Waypoint home at the surface, then DEPLOY=false (all
stop). uSimMarineV22 is given uSimAUV's turning (38 deg/s at most, at any speed, no speed
lost in a turn) and pMarinePIDV22 uSimAUV's heading loop (1 deg/s per degree off): with
MOOS-IvP's defaults (turn_rate 70 at 5 m/s, so 21 % of it at 1.5 m/s, 0.85 of the speed lost
at full rudder, yaw_pid_kp 0.5) the helm turns a 10 m lane's end in a loop at 0.95 m/s and
leaves the region. uSimMarineV22's water depth is flat, so a client in this script posts WATER_DEPTH (the
grid's, or a rock's top under the vehicle) at the vehicle's position every 0.5 s of MOOS time.

Each run is measured by the same code here: ours on uSimAUV's trajectory file (the truth,
not the dead-reckoned NAV_X/NAV_Y) and the phases and fixes of its MCAP log, the helm on its
MCAP log (uSimMarineV22's NAV_* are the truth: it has no dead reckoning). The figures: survey
time (from the first motion to the end of the pattern, and to the arrival home), coverage
(of each lane, sampled every 1 m, the fraction the vehicle passed within 2 m of while
surveying: ours in pGuideDCF's survey phase, the helm while its survey BHV_Waypoint runs
and the vehicle is 0.5 m down or deeper; also a common definition for both: every row 0.5 m
down or deeper before the pattern's end), cross-track p50/p99 to the pattern's polyline
while surveying, the least clearance to the obstacles (horizontal, to the circles and
polygons of the obstacle file, and in the water column with the rocks' tops), the least
altitude (above the grid or a rock's top) and the time under 2 m, the deepest depth past
25 m, the time at the surface (shallower than 0.5 m) from the first dive, and the GPS fixes.
Ours' figures are checked against mission-report's summary.json. docs/survey-vs-helm.md
gives the figures.
Python 3 standard library only.
"""

import argparse
import atexit
import json
import math
import os
import re
import select
import shutil
import signal
import socket
import statistics
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

from ivp_blocks import avoid_obstacle_block, marine_pid_block

# pMarinePIDV22's yaw gain here, and why
YAW_COMMENT = """// s4_delta's gains but the yaw's: uSimMarineV22 turns at a rate in proportion to the rudder
// (0.384 deg/s per unit at this thrust and turn_rate), so 2.6 makes uSimAUV's heading loop
// (1 deg/s per degree off, up to 38 deg/s); s4_delta's 0.5 turns 5 times slower"""

ROOT = Path(__file__).resolve().parent.parent
SURFACE_DEPTH = 0.5      # m: shallower is at the surface (mission-report's SURFACE_DEPTH)
LANE_STEP = 1.0          # m: lanes sampled this often (mission-report's LANE_STEP)
XTRACK_BOUND = 2.0       # m: a lane's point is covered within this
MIN_ALTITUDE = 2.0       # m: pGuideDCF's min_altitude, BHV_MinAltitudeX's
MAX_DEPTH = 25.0         # m: pSafetyEnvelope's max_depth, BHV_MaxDepth's
FIX_GAP = 10.0           # s: GPS_UPDATE_RECEIVED posts closer than this are one fix
MOVE_SPEED = 0.01        # m/s: the first motion (mission-report's t_move)


# ---------------------------------------------------------------------------------------------
# the mission's files

def strip_comment(line):
    i = line.find("//")
    return line if i < 0 else line[:i]


def read_blocks(text):
    """A .moos file's global keys and ProcessConfig blocks: {name: [(key, value)]}, '' global."""
    blocks, name, pending = {"": []}, "", None
    for raw in text.splitlines():
        line = strip_comment(raw).strip()
        if not line:
            continue
        m = re.match(r"(?i)processconfig\s*=\s*(\S+)", line)
        if m:
            pending = m.group(1)
            continue
        if line == "{" and pending:
            name, pending = pending, None
            blocks.setdefault(name, [])
            continue
        if line == "}":
            name = ""
            continue
        if "=" in line:
            k, v = line.split("=", 1)
            blocks.setdefault(name, []).append((k.strip(), v.strip()))
    return blocks


def block_get(blocks, name, key, default=None):
    for k, v in blocks.get(name, []):
        if k.lower() == key.lower():
            return v
    return default


def set_key(text, block, key, value):
    """The .moos text with `key`'s value in ProcessConfig = block (or the global key when
    block is None) replaced, the line's comment kept."""
    out, current, pending, done = [], None, None, False
    for line in text.splitlines(keepends=True):
        s = strip_comment(line).strip()
        m = re.match(r"(?i)processconfig\s*=\s*(\S+)", s)
        if m:
            pending = m.group(1)
        elif s == "{" and pending:
            current, pending = pending, None
        elif s == "}":
            current = None
        elif current == block and re.match(rf"(?i)\s*{re.escape(key)}\s*=", line) and not done:
            body, sep, comment = line.partition("//")
            lead = re.match(r"\s*\S+?\s*=\s*", body).group(0)
            nl = "\n" if line.endswith("\n") else ""
            line = f"{lead}{value}" + (f"   //{comment.rstrip(chr(10))}" if sep else "") + nl
            done = True
        out.append(line)
    if not done:
        raise SystemExit(f"compare-survey: no `{key}` in {block or 'the global keys'}")
    return "".join(out)


def parse_kv(text):
    """`a=1, b={x,y:z}, c=w` -> [(a, 1), (b, {x,y:z}), (c, w)] (commas inside braces kept)."""
    items, depth, cur = [], 0, ""
    for ch in text:
        if ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
        if ch == "," and depth == 0:
            items.append(cur)
            cur = ""
        else:
            cur += ch
    items.append(cur)
    out = []
    for it in items:
        if "=" in it:
            k, v = it.split("=", 1)
            out.append((k.strip(), v.strip()))
        elif it.strip():
            out.append((it.strip(), ""))
    return out


def parse_pts(text):
    inner = text.strip().lstrip("{").rstrip("}")
    return [tuple(float(v) for v in p.split(",")[:2]) for p in inner.split(":") if p.strip()]


def read_obstacles(path):
    """The obstacle file: [{kind, circle (x, y, r) | polygon [(x, y)], top, label}]."""
    obs = []
    for n, raw in enumerate(Path(path).read_text().splitlines(), 1):
        line = strip_comment(raw).strip()
        if not line:
            continue
        kind, _, spec = line.partition("=")
        kind = kind.strip().lower()
        kv = dict((k.lower(), v) for k, v in parse_kv(spec))
        o = {"kind": kind, "label": kv.get("label", f"obs_{n}"),
             "top": float(kv["top_depth"]) if "top_depth" in kv else None}
        if kind == "circle":
            o["circle"] = (float(kv["x"]), float(kv["y"]), float(kv["radius"]))
        elif kind == "polygon":
            o["polygon"] = parse_pts(kv["pts"])
        else:
            raise SystemExit(f"compare-survey: {path}:{n}: unknown obstacle kind {kind!r}")
        obs.append(o)
    return obs


def segment_distance(px, py, ax, ay, bx, by):
    dx, dy = bx - ax, by - ay
    L = dx * dx + dy * dy
    t = 0.0 if L == 0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / L))
    return math.hypot(px - (ax + t * dx), py - (ay + t * dy))


def signed_distance(o, x, y):
    """Horizontal distance from (x, y) to the obstacle's footprint, negative inside."""
    if "circle" in o:
        cx, cy, r = o["circle"]
        return math.hypot(x - cx, y - cy) - r
    pts = o["polygon"]
    d = min(segment_distance(x, y, *pts[i], *pts[(i + 1) % len(pts)]) for i in range(len(pts)))
    inside = False
    for i in range(len(pts)):
        (x1, y1), (x2, y2) = pts[i], pts[(i + 1) % len(pts)]
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return -d if inside else d


def column_clearance(h, top, depth):
    """dcf::column::column_clearance: horizontal beside a rock as deep as the vehicle, the
    height over its top above its footprint, the distance to its top's rim beside it."""
    if top is None:
        return h
    above = top - depth
    if not above > 0:
        return h
    return above if h <= 0 else math.hypot(h, above)


def circle_polygon(x, y, r, n=16):
    """A regular n-gon around the circle (its edges touch it), as pObstacleMgr takes polygons
    (compare-helm.py's)."""
    R = r / math.cos(math.pi / n)
    return [(x + R * math.cos(2 * math.pi * k / n), y + R * math.sin(2 * math.pi * k / n)) for k in range(n)]


class Seabed:
    """An ESRI ASCII grid (auv_sim::asc, auv_sim::seabed): row 0 the northernmost, bilinear
    between the four nearest cell centres, unknown (None) off the grid or at NODATA."""

    def __init__(self, path):
        header, rows = {}, []
        for line in Path(path).read_text().splitlines():
            w = line.split()
            if not w:
                continue
            try:
                float(w[0])
            except ValueError:
                header[w[0].lower()] = float(w[1])
                continue
            rows.append([float(v) for v in w])
        self.cols, self.rows, self.cell = int(header["ncols"]), int(header["nrows"]), header["cellsize"]
        nodata = header.get("nodata_value")
        self.d = [[math.nan if v == nodata else v for v in r] for r in rows]
        if "xllcorner" in header:
            self.cx0, self.cy0 = header["xllcorner"] + self.cell / 2, header["yllcorner"] + self.cell / 2
        else:
            self.cx0, self.cy0 = header["xllcenter"], header["yllcenter"]
        self.lo = (self.cx0 - self.cell / 2, self.cy0 - self.cell / 2)
        self.hi = (self.lo[0] + self.cols * self.cell, self.lo[1] + self.rows * self.cell)

    def depth_at(self, x, y):
        if not (self.lo[0] <= x <= self.hi[0] and self.lo[1] <= y <= self.hi[1]):
            return None
        fc = min(max((x - self.cx0) / self.cell, 0.0), self.cols - 1)
        north = self.cy0 + (self.rows - 1) * self.cell
        fr = min(max((north - y) / self.cell, 0.0), self.rows - 1)
        c0, r0 = int(math.floor(fc)), int(math.floor(fr))
        c1, r1 = min(c0 + 1, self.cols - 1), min(r0 + 1, self.rows - 1)
        tc, tr = fc - c0, fr - r0
        a, b, c, d = self.d[r0][c0], self.d[r0][c1], self.d[r1][c0], self.d[r1][c1]
        z = (a * (1 - tc) + b * tc) * (1 - tr) + (c * (1 - tc) + d * tc) * tr
        return z if math.isfinite(z) else None


def bottom_at(seabed, obstacles, x, y):
    """What an altimeter sees under (x, y): the seabed, or the top of a rock with a top under
    it (a rock without a top reaches the surface: standing in it is a collision, and the
    seabed is kept)."""
    z = seabed.depth_at(x, y)
    for o in obstacles:
        if o["top"] is not None and signed_distance(o, x, y) <= 0:
            z = o["top"] if z is None else min(z, o["top"])
    return z


def lawnmower(spec):
    """MOOS-IvP's format=lawnmower (XYPatternBlock, docs: ivp-semantics §1.4): the points in
    flying order; the lanes are the pairs (0,1), (2,3), ..."""
    kv = {k.lower(): v for k, v in parse_kv(spec)}
    x, y = float(kv["x"]), float(kv["y"])
    W, L = float(kv["width"]), float(kv["height"])
    S = float(kv.get("lane_width", kv.get("swath")))
    A = float(kv.get("degs", 0))
    sx, sy = float(kv.get("startx", 0)), float(kv.get("starty", 0))
    if kv.get("rows", "ew").lower() not in ("north-south", "ns"):
        W, L, A = L, W, A + 90
    if W <= 0:
        W = 40
    if L <= 0:
        L = 80
    if S <= 0:
        S = 10
    if A < 1:
        A = 0

    def project(ang, d, px, py):
        r = math.radians(ang)
        return px + d * math.sin(r), py + d * math.cos(r)

    n = int(W / S + 1 + 0.99999)
    lanes = []
    for i in range(n):
        di = W / 2 - i * S
        m = project(A - 90, di, x, y) if di >= 0 else project(A + 90, -di, x, y)
        p0 = project(A, L / 2, *m)
        p1 = project(A - 180, L / 2, *m)
        lanes.append((p0, p1))
    cands = [lanes[0][0], lanes[0][1], lanes[-1][0], lanes[-1][1]]
    best = 0
    for k in range(1, 4):
        if math.dist((sx, sy), cands[k]) < math.dist((sx, sy), cands[best]):
            best = k
    if best >= 2:
        lanes.reverse()
    z = best in (0, 2)
    pts = []
    for i, (p0, p1) in enumerate(lanes):
        fwd = z if i % 2 == 0 else not z
        pts += [p0, p1] if fwd else [p1, p0]
    snap = float(kv.get("snap", 1e-5))
    if snap > 0:
        pts = [(round(px / snap) * snap, round(py / snap) * snap) for px, py in pts]
    pts = [(round(px, 6) + 0.0, round(py, 6) + 0.0) for px, py in pts]
    return pts


class Setup:
    """What both sides fly, read from mission/survey.moos."""

    def __init__(self, mission):
        self.mission = Path(mission).resolve()
        self.text = self.mission.read_text()
        b = read_blocks(self.text)
        self.blocks = b
        here = self.mission.parent
        sim, guide, env = "uSimAUV", "pGuideDCF", "pSafetyEnvelope"
        self.obstacle_file = here / block_get(b, sim, "obstacle_file")
        self.seabed_file = here / block_get(b, sim, "bathymetry")
        self.obstacles = read_obstacles(self.obstacle_file)
        self.seabed = Seabed(self.seabed_file)
        start = dict((k.lower(), v) for k, v in parse_kv(block_get(b, sim, "start_pos")))
        self.start = (float(start["x"]), float(start["y"]))
        self.start_heading = float(start.get("heading", 0))
        self.warp = float(block_get(b, "", "MOOSTimeWarp", 1))
        self.max_speed = float(block_get(b, sim, "max_speed", 3.0)) * 0.514444  # kt
        self.buoyancy_rate = float(block_get(b, sim, "buoyancy_rate", 0.025))
        self.max_depth_rate = float(block_get(b, sim, "max_depth_rate", 0.5))
        wp = block_get(b, guide, "waypoints")
        items = [(k, v) for k, v in parse_kv(wp)]
        self.altitude = next((float(v) for k, v in items if k.lower() == "altitude"), None)
        self.pattern_spec = ", ".join(f"{k}={v}" if v else k for k, v in items
                                      if k.lower() not in ("altitude", "depth"))
        self.pattern = lawnmower(self.pattern_spec)
        self.lanes = [(self.pattern[i], self.pattern[i + 1]) for i in range(0, len(self.pattern) - 1, 2)]
        self.lead = float(block_get(b, guide, "lead", 0))
        self.lead_damper = float(block_get(b, guide, "lead_damper", 0))
        self.capture_radius = float(block_get(b, guide, "capture_radius", 1.0))
        self.surface_period = float(block_get(b, guide, "surface_period", 0))
        self.max_time_at_surface = float(block_get(b, guide, "max_time_at_surface", 300))
        self.ascent_speed = float(block_get(b, guide, "ascent_speed", 1.0))
        rp = block_get(b, guide, "return_point")
        self.return_point = tuple(float(v) for v in rp.split(",")[:2])
        self.min_altitude = float(block_get(b, guide, "min_altitude", MIN_ALTITUDE))
        self.region = block_get(b, env, "region")
        self.env_max_depth = float(block_get(b, env, "max_depth", MAX_DEPTH))
        self.env_min_altitude = float(block_get(b, env, "min_altitude", 0))
        self.env_max_time = float(block_get(b, env, "max_time", 0))
        self.gps_fix_time = float(block_get(b, sim, "gps_fix_time", 1))
        # the box: the lanes' extent; its mean seabed sampled every metre
        xs = [p[0] for p in self.pattern]
        ys = [p[1] for p in self.pattern]
        depths = [self.seabed.depth_at(x, y) for x in frange(min(xs), max(xs), 1.0)
                  for y in frange(min(ys), max(ys), 1.0)]
        depths = [d for d in depths if d is not None]
        self.box = (min(xs), min(ys), max(xs), max(ys))
        self.box_mean_seabed = sum(depths) / len(depths)
        self.helm_depth = round(self.box_mean_seabed - (self.altitude or 4.0), 1)
        self.start_water_depth = self.seabed.depth_at(*self.start)


def frange(a, b, step):
    n = int(round((b - a) / step))
    return [a + k * step for k in range(n + 1)]


# ---------------------------------------------------------------------------------------------
# a MOOS client in the standard library (the V10 wire protocol: docs/moos-lite-client.md)

BANNER = b"ELKS CAN'T DANCE 2/8/10".ljust(32, b"\0")


def _s(b):
    return struct.pack("<i", len(b)) + b


def encode_message(mtype, dtype, key, src=b"", t=-1.0, dval=-1.0, dval2=-1.0, sval=b"", mid=-1):
    body = (struct.pack("<i", mid) + mtype + dtype + _s(src) + _s(b"") + _s(b"") + _s(key)
            + struct.pack("<ddd", t, dval, dval2) + _s(sval))
    return struct.pack("<i", len(body) + 4) + body


def encode_packet(messages):
    body = b"".join(messages)
    return struct.pack("<iiB", 9 + len(body), len(messages), 0) + body


def decode_packet(buf):
    """[(type, key, time, dval, sval)] of one packet's bytes."""
    n = struct.unpack_from("<i", buf, 4)[0]
    off, out = 9, []
    for _ in range(n):
        start = off
        length, _mid = struct.unpack_from("<ii", buf, off)
        mtype, dtype = buf[off + 8:off + 9], buf[off + 9:off + 10]
        off += 10
        strs = []
        for _k in range(4):
            L = struct.unpack_from("<i", buf, off)[0]
            strs.append(buf[off + 4:off + 4 + L])
            off += 4 + L
        t, dval, _d2 = struct.unpack_from("<ddd", buf, off)
        off += 24
        L = struct.unpack_from("<i", buf, off)[0]
        sval = buf[off + 4:off + 4 + L]
        off = start + length
        out.append((mtype, strs[3].decode("latin-1"), t, dval if dtype == b"D" else None,
                    sval.decode("latin-1")))
    return out


class MoosClient:
    """Just enough of an asynchronous MOOS client: the handshake, REGISTER, NOTIFY, mail."""

    def __init__(self, port, name, warp, timeout=30.0):
        self.name, self.warp, self.buf = name.encode(), warp, b""
        deadline = time.time() + timeout
        while True:
            try:
                self.sock = socket.create_connection(("127.0.0.1", port), timeout=2)
                break
            except OSError:
                if time.time() > deadline:
                    raise
                time.sleep(0.1)
        self.sock.sendall(BANNER + encode_packet([encode_message(
            b"i", b"S", b"asynchronous", t=self.now(), sval=self.name)]))
        reply = self._read_packet(timeout)
        if not reply or reply[0][0] != b"W":
            raise RuntimeError(f"no WELCOME from the MOOSDB on port {port}: {reply!r}")
        self.sock.setblocking(False)

    def now(self):
        # MOOSTime: the wall clock times the warp (libMOOS; the DB on this host: no skew)
        return time.time() * self.warp

    def _read_packet(self, timeout):
        deadline = time.time() + timeout
        while True:
            if len(self.buf) >= 4:
                total = struct.unpack_from("<i", self.buf)[0]
                if len(self.buf) >= total:
                    pkt, self.buf = self.buf[:total], self.buf[total:]
                    return decode_packet(pkt)
            r, _, _ = select.select([self.sock], [], [], max(0.0, deadline - time.time()))
            if not r:
                return None
            data = self.sock.recv(65536)
            if not data:
                raise ConnectionError("the MOOSDB closed the connection")
            self.buf += data

    def send(self, messages):
        self.sock.setblocking(True)
        try:
            self.sock.sendall(encode_packet(messages))
        finally:
            self.sock.setblocking(False)

    def register(self, *keys):
        self.send([encode_message(b"R", b"D", k.encode(), src=self.name, t=self.now(), dval=0.0)
                   for k in keys])

    def notify(self, key, value):
        self.send([encode_message(b"N", b"D", key.encode(), src=self.name, t=self.now(),
                                  dval=float(value))])

    def mail(self, timeout):
        """Every message that came within `timeout` seconds (wall)."""
        out = []
        r, _, _ = select.select([self.sock], [], [], timeout)
        if r:
            data = self.sock.recv(1 << 20)
            if not data:
                raise ConnectionError("the MOOSDB closed the connection")
            self.buf += data
        while len(self.buf) >= 4:
            total = struct.unpack_from("<i", self.buf)[0]
            if len(self.buf) < total:
                break
            pkt, self.buf = self.buf[:total], self.buf[total:]
            out += decode_packet(pkt)
        return out

    def close(self):
        try:
            self.sock.close()
        except OSError:
            pass


class SeabedClient(threading.Thread):
    """uSimMarineV22 has one water depth: post WATER_DEPTH, the grid's depth (or a rock's top)
    under NAV_X/NAV_Y, every `period` seconds of MOOS time."""

    def __init__(self, port, warp, setup, period=0.5):
        super().__init__(daemon=True)
        self.port, self.warp, self.setup, self.period = port, warp, setup, period
        self.stop = threading.Event()
        self.posts, self.error, self.off_grid = 0, None, 0

    def run(self):
        try:
            c = MoosClient(self.port, "uSeabedDepth_py", self.warp)
        except Exception as e:  # noqa: BLE001 (reported in the run's figures)
            self.error = f"cannot connect: {e}"
            return
        try:
            c.register("NAV_X", "NAV_Y")
            x = y = None
            wall_period = self.period / self.warp
            next_post = time.time()
            while not self.stop.is_set():
                for mtype, key, _t, dval, _s in c.mail(max(0.0, min(0.02, next_post - time.time()))):
                    if mtype == b"N" and dval is not None:
                        if key == "NAV_X":
                            x = dval
                        elif key == "NAV_Y":
                            y = dval
                if time.time() >= next_post:
                    next_post += wall_period
                    if x is not None and y is not None:
                        z = bottom_at(self.setup.seabed, self.setup.obstacles, x, y)
                        if z is None:
                            self.off_grid += 1
                        else:
                            c.notify("WATER_DEPTH", z)
                            self.posts += 1
        except Exception as e:  # noqa: BLE001
            if not self.stop.is_set():
                self.error = str(e)
        finally:
            c.close()


# ---------------------------------------------------------------------------------------------
# processes: each started in its own process group, every group stopped on the way out

def descendants(pid):
    kids = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
                ppid = int(stat[stat.rfind(")") + 2:].split()[1])
                kids.setdefault(ppid, []).append(int(d.name))
            except (OSError, ValueError, IndexError):
                pass
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        for k in kids.get(p, []):
            out.append(k)
            todo.append(k)
    return out


class Processes:
    def __init__(self):
        self.live = []

    def start(self, cmd, **kw):
        p = subprocess.Popen(cmd, start_new_session=True, **kw)
        self.live.append(p)
        return p

    def stop(self, p, grace=10.0):
        """SIGTERM to the process's group (moos-launch then stops its apps, each in a group
        of its own), SIGKILL to every group still there after `grace`."""
        groups = {p.pid}
        for k in descendants(p.pid):
            try:
                groups.add(os.getpgid(k))
            except OSError:
                pass
        for g in groups:
            try:
                os.killpg(g, signal.SIGTERM)
            except OSError:
                pass
        deadline = time.time() + grace
        while time.time() < deadline:
            if p.poll() is not None and not any(alive_group(g) for g in groups):
                break
            time.sleep(0.1)
        for g in groups:
            try:
                os.killpg(g, signal.SIGKILL)
            except OSError:
                pass
        try:
            p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            pass
        if p in self.live:
            self.live.remove(p)

    def stop_all(self):
        for p in list(reversed(self.live)):
            self.stop(p)


def alive_group(g):
    try:
        os.killpg(g, 0)
        return True
    except OSError:
        return False


PROCS = Processes()
atexit.register(PROCS.stop_all)


def on_signal(signum, _frame):
    raise SystemExit(128 + signum)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_port(port, timeout=15.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                return True
        except OSError:
            time.sleep(0.1)
    return False


def read_log(bin_dir, mcap, keys):
    """The log's messages of `keys`: [(time, key, value)] in order (moos-mcap cat --json)."""
    cmd = [str(bin_dir / "moos-mcap"), "cat", "--json"]
    for k in keys:
        cmd += ["--var", k]
    cmd.append(str(mcap))
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    rows = []
    for line in out.splitlines():
        m = json.loads(line)
        rows.append((m["time"], m["key"], m["value"]))
    return rows


# ---------------------------------------------------------------------------------------------
# the figures, one code for both

def quantile(v, q):
    """mission-report survey.rs's: the value at round((n - 1) q) of the sorted values."""
    if not v:
        return None
    v = sorted(v)
    return v[int(round((len(v) - 1) * q))]


def count_fixes(times, t_from, t_to):
    """GPS fixes in [t_from, t_to]: posts closer than FIX_GAP to the previous one are the same fix."""
    n, last = 0, None
    for t in sorted(times):
        if t < t_from or t > t_to:
            continue
        if last is None or t - last > FIX_GAP:
            n += 1
        last = t
    return n


def measure(setup, rows, surveying, t_pattern_end, t_home, t_end, fixes):
    """The figures of one run. rows: [(t, x, y, depth, speed, altitude_logged)] (the truth);
    surveying: a flag per row; t_pattern_end, t_home: MOOS times of the pattern's end and the
    arrival home (None: not reached); t_end: the end of the time at the surface (ours: the
    hold, the helm: home); fixes: the GPS_UPDATE_RECEIVED times."""
    t0 = rows[0][0]
    t_move = next((r[0] for r in rows if r[4] > MOVE_SPEED), None)
    last = rows[-1][0]
    end_pattern = t_pattern_end if t_pattern_end is not None else last
    # coverage and cross-track while surveying
    surv = [(r[1], r[2]) for r, s in zip(rows, surveying) if s]
    common = [(r[1], r[2]) for r in rows if r[3] >= SURFACE_DEPTH and r[0] <= end_pattern]

    def cover(points):
        lanes, hit_all, n_all = [], 0, 0
        b2 = XTRACK_BOUND * XTRACK_BOUND
        for (ax, ay), (bx, by) in setup.lanes:
            n = max(1, math.ceil(math.hypot(bx - ax, by - ay) / LANE_STEP))
            # only the rows near the lane can count
            near = [(x, y) for x, y in points
                    if segment_distance(x, y, ax, ay, bx, by) <= XTRACK_BOUND]
            hit = 0
            for k in range(n + 1):
                px, py = ax + (bx - ax) * k / n, ay + (by - ay) * k / n
                if any((x - px) ** 2 + (y - py) ** 2 <= b2 for x, y in near):
                    hit += 1
            lanes.append(hit / (n + 1))
            hit_all += hit
            n_all += n + 1
        return (hit_all / n_all if n_all else 0.0), lanes

    coverage, lanes = cover(surv)
    coverage_common, lanes_common = cover(common)
    pat = setup.pattern
    off = [min(segment_distance(x, y, *pat[i], *pat[i + 1]) for i in range(len(pat) - 1)) for x, y in surv]
    # clearance: horizontal to every footprint, and in the water column with the tops
    h_min, h_lab, c_min, c_lab = math.inf, None, math.inf, None
    for r in rows:
        for o in setup.obstacles:
            h = signed_distance(o, r[1], r[2])
            if h < h_min:
                h_min, h_lab = h, o["label"]
            c = column_clearance(h, o["top"], r[3])
            if c < c_min:
                c_min, c_lab = c, o["label"]
    # altitude over what is below (the grid, a rock's top), the deepest depth
    alt, alt_logged, below_min, prev = math.inf, math.inf, 0.0, None
    for r in rows:
        z = bottom_at(setup.seabed, setup.obstacles, r[1], r[2])
        a = None if z is None else z - r[3]
        if a is not None:
            alt = min(alt, a)
        if r[5] is not None:
            alt_logged = min(alt_logged, r[5])
        if prev is not None and prev[1] is not None and prev[1] < MIN_ALTITUDE:
            below_min += r[0] - prev[0]
        prev = (r[0], a)
    max_depth = max(r[3] for r in rows)
    # at the surface: from the first row below it, to the pattern's end and to the end
    first_down = next((i for i, r in enumerate(rows) if r[3] >= SURFACE_DEPTH), None)

    def surface_time(until):
        s = 0.0
        if first_down is None:
            return s
        for a, b in zip(rows[first_down:], rows[first_down + 1:]):
            if b[0] > until:
                break
            if a[3] < SURFACE_DEPTH:
                s += b[0] - a[0]
        return s

    # mission-report's t_reach: every way-point in turn within the capture radius, from the first row
    nxt, t_reach = 0, None
    for r in rows:
        if nxt < len(pat) and math.hypot(r[1] - pat[nxt][0], r[2] - pat[nxt][1]) <= setup.capture_radius:
            nxt += 1
            if nxt == len(pat):
                t_reach = r[0] - t0
                break
    length = sum(math.hypot(b[1] - a[1], b[2] - a[2]) for a, b in zip(rows, rows[1:]))
    t_first_down = rows[first_down][0] if first_down is not None else None
    since = (lambda t: None if t is None or t_move is None else t - t_move)
    return {
        "t_first_motion": None if t_move is None else t_move - t0,
        "survey_time": since(t_pattern_end),
        "home_time": since(t_home),
        "t_reach_from_first_row": t_reach,
        "waypoints_reached": nxt,
        "waypoints": len(pat),
        "coverage": coverage,
        "lanes": lanes,
        "least_lane": min(lanes) if lanes else None,
        "coverage_common": coverage_common,
        "lanes_common": lanes_common,
        "xtrack_p50": quantile(off, 0.5),
        "xtrack_p99": quantile(off, 0.99),
        "surveying_rows": len(surv),
        "min_clearance_horizontal": h_min,
        "min_clearance_horizontal_to": h_lab,
        "min_clearance_column": c_min,
        "min_clearance_column_to": c_lab,
        "collided": c_min < 0,
        "min_altitude": alt if math.isfinite(alt) else None,
        "min_altitude_logged": alt_logged if math.isfinite(alt_logged) else None,
        "time_below_min_altitude": below_min,
        "max_depth": max_depth,
        "depth_excursion": max_depth - MAX_DEPTH,
        "time_at_surface_survey": surface_time(end_pattern),
        "time_at_surface": surface_time(t_end if t_end is not None else last),
        "fixes_survey": count_fixes(fixes, t_first_down or t0, end_pattern),
        "fixes_total": count_fixes(fixes, t0, last),
        "fix_posts": len(fixes),
        "path_length": length,
        "rows": len(rows),
        "duration": last - t0,
        # for the map: every 5th position, to the arrival home
        "track": [[round(r[1], 2), round(r[2], 2)] for r in rows[::5]
                  if t_end is None or r[0] <= t_end],
    }


def svg_map(setup, tracks, path):
    """The box's lanes, the rocks (dark: they reach the survey's depth; light: below it, which
    ours passes over and the helm was given full height) and each side's first run, as SVG."""
    xs = [x for t in tracks.values() for x, _ in t] + [p[0] for p in setup.pattern]
    ys = [y for t in tracks.values() for _, y in t] + [p[1] for p in setup.pattern]
    x0, x1, y0, y1 = min(xs) - 5, max(xs) + 5, min(ys) - 5, max(ys) + 5
    k = 8.0  # px per metre
    w, h = (x1 - x0) * k, (y1 - y0) * k + 60

    def X(x):
        return (x - x0) * k

    def Y(y):
        return (y1 - y) * k

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0f}" height="{h:.0f}" '
           f'font-family="sans-serif" font-size="13">',
           f'<rect width="{w:.0f}" height="{h:.0f}" fill="white"/>']
    for (ax, ay), (bx, by) in setup.lanes:
        out.append(f'<line x1="{X(ax):.1f}" y1="{Y(ay):.1f}" x2="{X(bx):.1f}" y2="{Y(by):.1f}" '
                   f'stroke="#bbb" stroke-width="6" stroke-linecap="round"/>')
    for o in setup.obstacles:
        low = o.get("top") is not None and o["top"] > setup.helm_depth + 1
        fill = "#ddd" if low else "#777"
        if "circle" in o:
            cx, cy, r = o["circle"]
            out.append(f'<circle cx="{X(cx):.1f}" cy="{Y(cy):.1f}" r="{r * k:.1f}" fill="{fill}"/>')
            lx, ly = cx + r + 0.5, cy
        else:
            pts = " ".join(f"{X(x):.1f},{Y(y):.1f}" for x, y in o["polygon"])
            out.append(f'<polygon points="{pts}" fill="{fill}"/>')
            lx, ly = max(x for x, _ in o["polygon"]) + 0.5, o["polygon"][0][1]
        out.append(f'<text x="{X(lx):.1f}" y="{Y(ly):.1f}" fill="#444">{o["label"]}</text>')
    colours = {"ours": "#1f77b4", "helm": "#d62728"}
    names = {"ours": "pGuideDCF (uSimAUV)", "helm": "pHelmIvP (uSimMarineV22)"}
    for i, (side, t) in enumerate(tracks.items()):
        pts = " ".join(f"{X(x):.1f},{Y(y):.1f}" for x, y in t)
        out.append(f'<polyline points="{pts}" fill="none" stroke="{colours[side]}" stroke-width="1.6"/>')
        out.append(f'<line x1="{10 + 260 * i}" y1="{h - 35:.0f}" x2="{40 + 260 * i}" y2="{h - 35:.0f}" '
                   f'stroke="{colours[side]}" stroke-width="3"/>')
        out.append(f'<text x="{46 + 260 * i}" y="{h - 30:.0f}">{names[side]}, run 1</text>')
    out.append(f'<text x="10" y="{h - 10:.0f}" fill="#444">light grey: the lanes; dark rocks reach the '
               f'survey depth, light ones are below it; 10 m = {10 * k:.0f} px</text>')
    out.append("</svg>")
    Path(path).write_text("\n".join(out) + "\n")


# ---------------------------------------------------------------------------------------------
# ours

def run_ours(args, setup, k, run_dir):
    run_dir.mkdir(parents=True, exist_ok=True)
    for f in (setup.obstacle_file, setup.seabed_file):
        shutil.copy(f, run_dir / f.name)
    port = free_port()
    text = set_key(setup.text, None, "ServerPort", str(port))
    text = set_key(text, "uSimAUV", "trajectory_file", "trajectory.csv")
    text = set_key(text, "pLogMCAP", "log_dir", ".")
    text = set_key(text, "uSimAUV", "obstacle_file", setup.obstacle_file.name)
    text = set_key(text, "uSimAUV", "bathymetry", setup.seabed_file.name)
    if args.warp:
        text = set_key(text, None, "MOOSTimeWarp", str(args.warp))
    mission = run_dir / "survey.moos"
    mission.write_text(text)
    cmd = [str(args.bin_dir / "moos-launch"), str(mission), "--bin-dir", str(args.bin_dir),
           "--until", "DCF_COMPLETE=true", "--timeout", str(args.timeout)]
    warp = args.warp or setup.warp
    started = time.time()
    with open(run_dir / "launch.log", "w") as log:
        p = PROCS.start(cmd, cwd=run_dir, stdout=log, stderr=subprocess.STDOUT)
        try:
            rc = p.wait(timeout=args.timeout / warp + 120)
        except subprocess.TimeoutExpired:
            rc = None
        PROCS.stop(p)
    wall = time.time() - started
    logs = sorted(run_dir.glob("*.mcap"))
    traj = run_dir / "trajectory.csv"
    if not logs or not traj.exists():
        return {"error": f"no log or trajectory (moos-launch rc {rc}): see {run_dir / 'launch.log'}"}
    rep_dir = run_dir / "report"
    rep = subprocess.run([str(args.bin_dir / "mission-report"), str(mission), "--log", str(logs[-1]),
                          "--out", str(rep_dir)], capture_output=True, text=True)
    (run_dir / "mission-report.txt").write_text(rep.stdout + rep.stderr)
    report = json.loads((rep_dir / "summary.json").read_text()) if (rep_dir / "summary.json").exists() else None
    # the truth
    rows = []
    with open(traj) as fh:
        head = fh.readline().strip().split(",")
        ix = {h: i for i, h in enumerate(head)}
        for line in fh:
            v = line.strip().split(",")
            if len(v) < len(head):
                continue
            try:
                alt = float(v[ix["altitude"]]) if v[ix["altitude"]] not in ("", "nan") else None
                rows.append((float(v[ix["t"]]), float(v[ix["x"]]), float(v[ix["y"]]), float(v[ix["depth"]]),
                             float(v[ix["speed"]]), alt))
            except ValueError:
                continue
    log = read_log(args.bin_dir, logs[-1], ["DCF_PHASE", "GPS_UPDATE_RECEIVED", "OBSTACLE_HIT", "ENVELOPE_STATE"])
    phases = []
    for t, key, val in log:
        if key == "DCF_PHASE":
            ph, _, rest = str(val).partition(",")
            phases.append((t, ph.strip(), rest.strip().removeprefix("reason=")))
    fixes = [t for t, key, _ in log if key == "GPS_UPDATE_RECEIVED"]
    breaches = sorted({str(v) for _, key, v in log if key == "ENVELOPE_STATE" and "breach" in str(v)})
    hits = sorted({str(v) for _, key, v in log if key == "OBSTACLE_HIT"})

    def phase_at(t):
        cur = None
        for pt, ph, _ in phases:
            if pt <= t:
                cur = ph
            else:
                break
        return cur

    surveying = [phase_at(r[0]) == "survey" for r in rows]
    t_pattern_end = next((t for t, ph, why in phases if ph == "return"), None)
    t_home = next((t for t, ph, why in phases if why == "at_return_point"), None)
    t_hold = next((t for t, ph, why in phases if ph == "hold"), None)
    fig = measure(setup, rows, surveying, t_pattern_end, t_home, t_hold, fixes)
    fig.update({"side": "ours", "run": k, "wall_s": wall, "launch_rc": rc, "port": port,
                "db": "moosdb-lite", "phases": [(t - rows[0][0], ph, why) for t, ph, why in phases],
                "envelope_breaches": breaches, "obstacle_hits": hits, "mission_report": None})
    if report:
        s = report.get("survey") or {}
        fig["mission_report"] = {
            "coverage": s.get("coverage"), "lanes": [l["within"] for l in s.get("lanes", [])],
            "xtrack_p50": s.get("xtrack_p50"), "xtrack_p99": s.get("xtrack_p99"),
            "time_at_surface": s.get("time_at_surface"), "fixes": len(s.get("fixes", [])),
            "min_clearance": report.get("min_clearance"), "min_altitude": report.get("min_altitude"),
            "max_depth": report.get("max_depth"), "t_reach": report.get("t_reach"),
            "collided": report.get("collided"),
        }
    return fig


# ---------------------------------------------------------------------------------------------
# the helm

def helm_moos(setup, port, warp, speed):
    sx, sy = setup.start
    given = []
    for o in setup.obstacles:
        pts = circle_polygon(*o["circle"]) if "circle" in o else o["polygon"]
        s = ":".join(f"{x:.3f},{y:.3f}" for x, y in pts)
        given.append(f"  given_obstacle = pts={{{s}}},label={o['label']}")
    given = "\n".join(given)
    return f"""// Generated by scripts/compare-survey.py from mission/survey.moos: the same survey for
// MOOS-IvP's pHelmIvP. The MOOSDB is MOOS-IvP's own, started by the script (moos-launch
// --external-db starts the rest); WATER_DEPTH comes from the script's client (the grid under
// the vehicle, uSimMarineV22's water depth being flat).

ServerHost   = localhost
ServerPort   = {port}
Community    = auv1
MOOSTimeWarp = {warp:g}
LatOrigin    = 43.825300
LongOrigin   = -70.330400

ProcessConfig = ANTLER
{{
  MSBetweenLaunches = 100
  Run = MOOSDB        @ NewConsole = false
  Run = pLogMCAP      @ NewConsole = false
  Run = uSimMarineV22 @ NewConsole = false
  Run = pMarinePIDV22 @ NewConsole = false
  Run = pNodeReporter @ NewConsole = false
  Run = pObstacleMgr  @ NewConsole = false
  Run = uTimerScript  @ NewConsole = false
  Run = pHelmIvP      @ NewConsole = false
}}

ProcessConfig = pLogMCAP
{{
  AppTick      = 50
  log_dir      = .
  file_pattern = helm_{{date}}_{{time}}.mcap
}}

ProcessConfig = uSimMarineV22
{{
  AppTick   = 10
  CommsTick = 10
  start_pos = x={sx:g}, y={sy:g}, speed=0, heading={setup.start_heading:g}, depth=0
  buoyancy_rate        = {setup.buoyancy_rate:g}
  max_depth_rate       = {setup.max_depth_rate:g}
  max_depth_rate_speed = 2.0
  // uSimAUV's vehicle turns at up to 38 deg/s at any speed and loses no speed in a turn; the
  // same here (a rate of 62 at the survey's thrust of 31 is 38 deg/s at full rudder, and the
  // turn-speed map's null rate as its full rate keeps it at every speed)
  turn_rate               = 62
  turn_spd_map_null_rate  = 62
  turn_spd_loss           = 0
  default_water_depth  = {setup.start_water_depth:.2f}   // then WATER_DEPTH from the grid
  prefix    = NAV
}}

{marine_pid_block(2.6, verbose=True, comment=YAW_COMMENT)}

ProcessConfig = pNodeReporter
{{
  AppTick         = 2
  CommsTick       = 2
  vessel_type     = UUV
  platform_length = 1.6
}}

ProcessConfig = pObstacleMgr
{{
  AppTick   = 4
  CommsTick = 4
  point_var = TRACKED_FEATURE
  post_view_polys = false
  given_max_duration = off
{given}
}}

ProcessConfig = uTimerScript
{{
  AppTick   = 4
  CommsTick = 4
  // s4_delta's GPS mark: a fix once TIME_AT_SURFACE > 2 (an integer, rounded: 2.5 s up)
  paused      = false
  reset_max   = any
  reset_time  = end
  condition   = TIME_AT_SURFACE > 2
  upon_awake  = restart
  script_name = GPS_SCRIPT
  event       = var=GPS_UPDATE_RECEIVED, val="RCVD_$(COUNT)", time=0
}}

ProcessConfig = pHelmIvP
{{
  AppTick   = 4
  CommsTick = 4
  behaviors = helm.bhv
  verbose   = false
  domain    = course:0:359:360
  domain    = speed:0:{2 * speed:.4f}:41
  domain    = depth:0:30:301
}}
"""


def helm_bhv(setup, speed):
    rx, ry = setup.return_point
    return f"""// Generated by scripts/compare-survey.py from mission/survey.moos (pGuideDCF's pattern,
// pSafetyEnvelope's region and limits), modes as MOOS-IvP's s4_delta.

initialize DEPLOY = true
initialize MOOS_MANUAL_OVERRIDE = false
initialize RETURN = false
initialize HOME_ARRIVED = false

set MODE = ACTIVE {{
  DEPLOY = true
}} INACTIVE

set MODE = RETURNING {{
  MODE = ACTIVE
  RETURN = true
}} SURVEYING

// the survey: pGuideDCF's lawnmower (without altitude=), lead and capture
Behavior = BHV_Waypoint
{{
  name      = waypt_survey
  pwt       = 100
  condition = MODE==SURVEYING
  runflag   = SURVEY_RUNNING = true
  idleflag  = SURVEY_RUNNING = false
  endflag   = SURVEY_RUNNING = false
  endflag   = RETURN = true
  speed          = {speed:.4f}
  lead           = {setup.lead:g}
  lead_damper    = {setup.lead_damper:g}
  capture_radius = {setup.capture_radius:g}
  slip_radius    = 10   // a lane's end missed while avoiding counts as reached
  points = {setup.pattern_spec}
}}

// constant altitude is not a MOOS-IvP behaviour: the depth {setup.altitude or 4:g} m above the box's mean seabed
// ({setup.box_mean_seabed:.2f} m), with BHV_MinAltitudeX below
Behavior = BHV_ConstantDepth
{{
  name      = const_depth
  pwt       = 100
  condition = MODE==SURVEYING
  duration  = no-time-limit
  depth     = {setup.helm_depth:g}
}}

Behavior = BHV_MinAltitudeX
{{
  name      = min_altitude
  pwt       = 200
  condition = DEPLOY = true
  duration  = no-time-limit
  min_altitude = {setup.min_altitude:g}
}}

Behavior = BHV_MaxDepth
{{
  name      = maxdepth
  pwt       = 200
  condition = DEPLOY = true
  duration  = no-time-limit
  max_depth = {setup.env_max_depth:g}
  tolerance = 1
}}

Behavior = BHV_PeriodicSurface
{{
  name      = periodic_surface
  pwt       = 1000
  condition = MODE==SURVEYING
  period              = {setup.surface_period:g}
  max_time_at_surface = {setup.max_time_at_surface:g}
  ascent_speed        = {setup.ascent_speed:g}
  ascent_grade        = fullspeed
  zero_speed_depth    = {SURFACE_DEPTH:g}
  mark_variable       = GPS_UPDATE_RECEIVED
}}

// as MOOS-IvP's m34_bo_alpha configures it (the 15 m outer distance: a rock may stand 10 m
// past a lane's end, where the helm has just turned onto the lane)
{avoid_obstacle_block(15)}

// pSafetyEnvelope's region and limits (a breach halts the helm)
Behavior = BHV_OpRegion
{{
  name      = opregion
  pwt       = 100
  condition = DEPLOY = true
  polygon   = {setup.region}
  trigger_exit_time = 0.5
  max_depth    = {setup.env_max_depth:g}
  min_altitude = {setup.env_min_altitude:g}
  max_time     = {setup.env_max_time:g}
  breached_poly_flag     = OPREGION_BREACH = poly
  breached_depth_flag    = OPREGION_BREACH = depth
  breached_altitude_flag = OPREGION_BREACH = altitude
  breached_time_flag     = OPREGION_BREACH = time
}}

// home at the surface (as pGuideDCF's return_point without a depth), then all stop
Behavior = BHV_Waypoint
{{
  name      = waypt_return
  pwt       = 100
  condition = MODE==RETURNING
  endflag   = HOME_ARRIVED = true
  endflag   = DEPLOY = false
  speed          = {speed:.4f}
  capture_radius = {setup.capture_radius:g}
  slip_radius    = 10
  point          = {rx:g},{ry:g}
}}

Behavior = BHV_ConstantDepth
{{
  name      = surface_return
  pwt       = 100
  condition = MODE==RETURNING
  duration  = no-time-limit
  depth     = 0
}}
"""


def run_helm(args, setup, k, run_dir):
    run_dir.mkdir(parents=True, exist_ok=True)
    port = free_port()
    warp = args.warp or setup.warp
    speed = args.helm_speed or setup.max_speed
    (run_dir / "helm.moos").write_text(helm_moos(setup, port, warp, speed))
    (run_dir / "helm.bhv").write_text(helm_bhv(setup, speed))
    env = dict(os.environ)
    env["PATH"] = f"{args.ivp_bin}:{env['PATH']}"
    started = time.time()
    db = None
    if args.helm_db == "ivp":
        dblog = open(run_dir / "moosdb.log", "w")
        db = PROCS.start([str(args.ivp_bin / "MOOSDB"), "helm.moos", "--moos_suicide_disable"],
                         cwd=run_dir, stdout=dblog, stderr=subprocess.STDOUT, env=env)
        if not wait_port(port):
            PROCS.stop(db)
            return {"error": f"MOOS-IvP's MOOSDB did not listen on {port}: see {run_dir / 'moosdb.log'}"}
    seabed = SeabedClient(port, warp, setup)
    cmd = [str(args.bin_dir / "moos-launch"), "helm.moos", "--bin-dir", str(args.bin_dir),
           "--until", "HOME_ARRIVED=true", "--timeout", str(args.timeout)]
    if db:
        cmd.append("--external-db")
    rc = None
    with open(run_dir / "launch.log", "w") as log:
        p = PROCS.start(cmd, cwd=run_dir, stdout=log, stderr=subprocess.STDOUT, env=env)
        try:
            if not db:
                wait_port(port)
            seabed.start()
            rc = p.wait(timeout=args.timeout / warp + 120)
        except subprocess.TimeoutExpired:
            rc = None
        finally:
            PROCS.stop(p)
            seabed.stop.set()
            seabed.join(timeout=5)
            if db:
                PROCS.stop(db)
    wall = time.time() - started
    logs = sorted(run_dir.glob("*.mcap"))
    if not logs:
        return {"error": f"no log (moos-launch rc {rc}): see {run_dir / 'launch.log'}"}
    keys = ["NAV_X", "NAV_Y", "NAV_DEPTH", "NAV_ALTITUDE", "NAV_SPEED", "SURVEY_RUNNING", "RETURN",
            "HOME_ARRIVED", "GPS_UPDATE_RECEIVED", "IVPHELM_ALLSTOP", "BHV_ERROR", "OPREGION_BREACH",
            "MODE", "PERIODIC_ASCEND", "IVPHELM_STATE"]
    log = read_log(args.bin_dir, logs[-1], keys)
    rows, cur = [], {}
    running, surveying = False, []
    t_pattern_end = t_home = None
    fixes, allstops, errors, breaches, modes = [], [], set(), set(), []
    for t, key, val in log:
        if key in ("NAV_X", "NAV_DEPTH", "NAV_ALTITUDE", "NAV_SPEED") and isinstance(val, (int, float)):
            cur[key] = val
        elif key == "NAV_Y" and isinstance(val, (int, float)) and "NAV_X" in cur:
            d = cur.get("NAV_DEPTH", 0.0)
            rows.append((t, cur["NAV_X"], val, d, cur.get("NAV_SPEED", 0.0), cur.get("NAV_ALTITUDE")))
            surveying.append(running and d >= SURFACE_DEPTH)
        elif key == "SURVEY_RUNNING":
            running = str(val).lower() == "true"
        elif key == "RETURN" and str(val).lower() == "true" and t_pattern_end is None:
            t_pattern_end = t
        elif key == "HOME_ARRIVED" and str(val).lower() == "true" and t_home is None:
            t_home = t
        elif key == "GPS_UPDATE_RECEIVED":
            fixes.append(t)
        elif key == "IVPHELM_ALLSTOP":
            if not allstops or allstops[-1][1] != val:
                allstops.append((t, val))
        elif key == "BHV_ERROR":
            errors.add(str(val))
        elif key == "OPREGION_BREACH":
            breaches.add(str(val))
        elif key == "MODE":
            if not modes or modes[-1][1] != val:
                modes.append((t, val))
    if not rows:
        return {"error": f"no NAV_X/NAV_Y in {logs[-1]}: see {run_dir / 'launch.log'}"}
    fig = measure(setup, rows, surveying, t_pattern_end, t_home, t_home, fixes)
    t0 = rows[0][0]
    fig.update({"side": "helm", "run": k, "wall_s": wall, "launch_rc": rc, "port": port,
                "db": "MOOS-IvP MOOSDB" if db else "moosdb-lite",
                "modes": [(t - t0, m) for t, m in modes],
                "allstops": [(t - t0, v) for t, v in allstops],
                "bhv_errors": sorted(errors), "opregion_breaches": sorted(breaches),
                "water_depth_posts": seabed.posts, "water_depth_error": seabed.error,
                "water_depth_off_grid": seabed.off_grid, "helm_depth": setup.helm_depth})
    return fig


# ---------------------------------------------------------------------------------------------
# the table

COLUMNS = [
    ("survey_time", "survey time", "{:.1f} s"),
    ("home_time", "home", "{:.1f} s"),
    ("coverage", "coverage", "pct"),
    ("coverage_common", "coverage, common", "pct"),
    ("least_lane", "least lane", "pct"),
    ("xtrack_p50", "x-track p50", "{:.2f} m"),
    ("xtrack_p99", "x-track p99", "{:.2f} m"),
    ("min_clearance_horizontal", "clearance, horizontal", "{:.2f} m"),
    ("min_clearance_column", "clearance, water column", "{:.2f} m"),
    ("min_altitude", "least altitude", "{:.2f} m"),
    ("time_below_min_altitude", "under 2 m altitude", "{:.1f} s"),
    ("depth_excursion", "deepest − 25 m", "{:.1f} m"),
    ("time_at_surface_survey", "at the surface, survey", "{:.1f} s"),
    ("time_at_surface", "at the surface, to the end", "{:.1f} s"),
    ("fixes_survey", "fixes, survey", "{:.1f}"),
    ("fixes_total", "fixes, all", "{:.1f}"),
]


def fmt(v, f):
    if v is None:
        return "–"
    if f == "pct":
        return f"{100 * v:.1f} %"
    return f.format(v)


def summarise(runs):
    out = {}
    for key, _, _ in COLUMNS + [("path_length", "", ""), ("wall_s", "", "")]:
        vals = [r[key] for r in runs if r.get(key) is not None]
        out[key] = None if not vals else {
            "mean": statistics.mean(vals), "min": min(vals), "max": max(vals),
            "sd": statistics.stdev(vals) if len(vals) > 1 else 0.0, "n": len(vals)}
    return out


def cell(s, f):
    if s is None:
        return "–"
    if s["n"] == 1 or s["min"] == s["max"]:
        return fmt(s["mean"], f)
    lo, hi = fmt(s["min"], f), fmt(s["max"], f)
    return f"{fmt(s['mean'], f)} ({lo.split(' ')[0]}–{hi})"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ivp-bin", type=Path, default=None,
                    help="MOOS-IvP's bin directory (pHelmIvP, uSimMarineV22, pMarinePIDV22, pNodeReporter, "
                         "pObstacleMgr, uTimerScript, MOOSDB); without it only ours runs")
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "compare-survey")
    ap.add_argument("--keep", action="store_true", help="keep the runs' folders (logs, trajectories, reports)")
    ap.add_argument("--runs", type=int, default=1, help="runs of each side (default 1)")
    ap.add_argument("--mission", type=Path, default=ROOT / "mission" / "survey.moos")
    ap.add_argument("--warp", type=float, default=None, help="MOOSTimeWarp (default: the mission's, 10)")
    ap.add_argument("--timeout", type=float, default=1800, help="MOOS seconds a run may take (default 1800)")
    ap.add_argument("--helm-speed", type=float, default=None,
                    help="BHV_Waypoint's speed [m/s] (default: uSimAUV's max_speed, 3 kt = 1.543 m/s, which "
                         "pGuideDCF cruises at; the speed domain is 0 to twice it in 41 points)")
    ap.add_argument("--helm-db", choices=["ivp", "lite"], default="ivp",
                    help="the helm's MOOSDB: MOOS-IvP's own (default) or moosdb-lite")
    ap.add_argument("--sides", default=None, help="comma-separated: ours,helm (default: ours and, with --ivp-bin, helm)")
    ap.add_argument("--bin-dir", type=Path, default=ROOT / "target" / "release")
    args = ap.parse_args()
    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGHUP, on_signal)
    sides = args.sides.split(",") if args.sides else ["ours"] + (["helm"] if args.ivp_bin else [])
    for s in sides:
        if s not in ("ours", "helm"):
            ap.error(f"unknown side {s!r}")
    if "helm" in sides:
        if not args.ivp_bin:
            ap.error("the helm needs --ivp-bin (MOOS-IvP's bin directory)")
        args.ivp_bin = args.ivp_bin.resolve()
        for exe in ("pHelmIvP", "uSimMarineV22", "pMarinePIDV22", "pNodeReporter", "pObstacleMgr",
                    "uTimerScript", "MOOSDB"):
            if not (args.ivp_bin / exe).exists():
                ap.error(f"no {exe} in {args.ivp_bin}")
    args.bin_dir = args.bin_dir.resolve()
    for exe in ("moos-launch", "moosdb-lite", "uSimAUV", "pGuideDCF", "pSafetyEnvelope", "pLogMCAP",
                "mission-report", "moos-mcap"):
        if not (args.bin_dir / exe).exists():
            ap.error(f"no {exe} in {args.bin_dir}: run cargo build --release --workspace --bins")
    setup = Setup(args.mission)
    args.out = args.out.resolve()
    args.out.mkdir(parents=True, exist_ok=True)
    speed = args.helm_speed or setup.max_speed
    warp = args.warp or setup.warp
    (args.out / "helm.moos").write_text(helm_moos(setup, 9000, warp, speed))
    (args.out / "helm.bhv").write_text(helm_bhv(setup, speed))
    print(f"{setup.mission.name}: {len(setup.lanes)} lanes, {len(setup.obstacles)} obstacles; box mean seabed "
          f"{setup.box_mean_seabed:.2f} m, the helm at {setup.helm_depth:g} m; {args.runs} run(s) of "
          f"{', '.join(sides)} at MOOSTimeWarp {warp:g}", file=sys.stderr)
    results = {s: [] for s in sides}
    jsonl = args.out / "runs.jsonl"
    with open(jsonl, "w") as out:
        for k in range(1, args.runs + 1):
            for s in sides:
                run_dir = args.out / f"{s}-{k}"
                if run_dir.exists():
                    shutil.rmtree(run_dir)
                r = (run_ours if s == "ours" else run_helm)(args, setup, k, run_dir)
                if "error" in r:
                    print(f"{s} run {k}: {r['error']}", file=sys.stderr)
                    out.write(json.dumps({"side": s, "run": k, **r}) + "\n")
                    continue
                results[s].append(r)
                out.write(json.dumps({k: v for k, v in r.items() if k != "track"}) + "\n")
                out.flush()
                t = "pattern not finished" if r["survey_time"] is None else f"survey {r['survey_time']:.1f} s"
                print(f"[{s} {k}/{args.runs}] {t}, coverage {100 * r['coverage']:.1f} %, clearance "
                      f"{r['min_clearance_horizontal']:.2f} m horizontal / {r['min_clearance_column']:.2f} m "
                      f"column, least altitude {fmt(r['min_altitude'], '{:.2f} m')}, {r['wall_s']:.0f} s wall",
                      file=sys.stderr)
                if not args.keep:
                    shutil.rmtree(run_dir, ignore_errors=True)
    tracks = {s: results[s][0].pop("track") for s in sides if results[s]}
    for s in sides:
        for r in results[s]:
            r.pop("track", None)
    if tracks:
        svg_map(setup, tracks, args.out / "survey-vs-helm.svg")
    summary = {s: summarise(results[s]) for s in sides}
    check = []
    for r in results.get("ours", []):
        m = r.get("mission_report")
        if not m:
            continue
        pairs = [("coverage", r["coverage"], m["coverage"]), ("xtrack_p50", r["xtrack_p50"], m["xtrack_p50"]),
                 ("xtrack_p99", r["xtrack_p99"], m["xtrack_p99"]),
                 ("time_at_surface", r["time_at_surface"], m["time_at_surface"]),
                 ("fixes", r["fixes_total"], m["fixes"]),
                 ("min_clearance (column)", r["min_clearance_column"], m["min_clearance"]),
                 ("min_altitude", r["min_altitude_logged"], m["min_altitude"]),
                 ("min_altitude (grid)", r["min_altitude"], m["min_altitude"]),
                 ("max_depth", r["max_depth"], m["max_depth"]),
                 ("t_reach", r["t_reach_from_first_row"], m["t_reach"])]
        check.append({"run": r["run"], "figures": [
            {"figure": n, "here": a, "mission_report": b,
             "rel_diff": None if a is None or b is None or b == 0 else (a - b) / abs(b)} for n, a, b in pairs]})
    doc = {"mission": str(setup.mission), "warp": warp, "runs_per_side": args.runs,
           "helm": {"speed": speed, "depth": setup.helm_depth, "box_mean_seabed": setup.box_mean_seabed,
                    "db": "MOOS-IvP MOOSDB" if args.helm_db == "ivp" else "moosdb-lite"},
           "summary": summary, "runs": results, "mission_report_check": check}
    names = {"ours": "ours: pGuideDCF + pSafetyEnvelope, uSimAUV, moosdb-lite",
             "helm": f"pHelmIvP, uSimMarineV22 + pMarinePIDV22, "
                     f"{'MOOS-IvP MOOSDB' if args.helm_db == 'ivp' else 'moosdb-lite'}"}
    lines = [
        "| run | runs | " + " | ".join(c[1] for c in COLUMNS) + " |",
        "|---|---:|" + "---:|" * len(COLUMNS),
    ]
    for s in sides:
        if not results[s]:
            lines.append(f"| {names[s]} | 0 | " + " | ".join("–" for _ in COLUMNS) + " |")
            continue
        lines.append(f"| {names[s]} | {len(results[s])} | "
                     + " | ".join(cell(summary[s][c[0]], c[2]) for c in COLUMNS) + " |")
    note = (f"Mean of the runs (and their range). Times from the first motion; coverage: of each lane, "
            f"sampled every {LANE_STEP:g} m, what the vehicle passed within {XTRACK_BOUND:g} m of while surveying "
            f"(ours: pGuideDCF's survey phase; the helm: its survey BHV_Waypoint running, {SURFACE_DEPTH:g} m down "
            f"or deeper), common: every row {SURFACE_DEPTH:g} m down or deeper before the pattern's end, both sides; "
            f"clearance horizontal: to the footprints of every rock of the obstacle file (ours passes over the low "
            f"ones by design), water column: with the rocks' tops (MOOS-IvP's obstacles have no top: the helm "
            f"was given every rock full height); the helm at a constant {setup.helm_depth:g} m (4 m above the box's "
            f"mean seabed, {setup.box_mean_seabed:.2f} m) with BHV_MinAltitudeX {setup.min_altitude:g} m, ours at 4 m "
            f"above the seabed; surface time from the first dive to the pattern's end and to the end (ours: the "
            f"hold, the helm: home); fixes: GPS_UPDATE_RECEIVED posts more than {FIX_GAP:g} s apart, from the first "
            f"dive to the pattern's end, and over the run.")
    table = "\n".join(lines)
    doc["table"] = table
    doc["note"] = note
    (args.out / "summary.json").write_text(json.dumps(doc, indent=2) + "\n")
    print()
    print(table)
    print()
    print(note)
    for c in check:
        bad = [f for f in c["figures"] if f["rel_diff"] is not None and abs(f["rel_diff"]) > 0.03]
        print(f"\nours run {c['run']} against mission-report: " + (
            "every figure within 3 %" if not bad else
            "; ".join(f"{f['figure']} {f['here']:.3f} here, {f['mission_report']:.3f} there" for f in bad)))
    print(f"\nruns: {jsonl}; summary and table: {args.out / 'summary.json'}; map: "
          f"{args.out / 'survey-vs-helm.svg'}; helm mission: "
          f"{args.out / 'helm.moos'}, {args.out / 'helm.bhv'}")


if __name__ == "__main__":
    try:
        main()
    finally:
        PROCS.stop_all()
