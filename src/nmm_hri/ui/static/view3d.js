/* A small 3D view on a 2D canvas (no WebGL needed): the table, objects as boxes, the arm as
   its chain of links, the person's skeleton and pointing ray. Drag, arrows, +/- to orbit. */
"use strict";

(function () {
  const COLOURS = { red: "#e53935", blue: "#1e88e5", green: "#43a047", yellow: "#fdd835",
    white: "#f5f5f5", black: "#303030", grey: "#9e9e9e", gray: "#9e9e9e", orange: "#fb8c00",
    purple: "#8e24aa", brown: "#6d4c41", pink: "#ec407a" };
  const BONES = [["left_shoulder", "right_shoulder"], ["right_shoulder", "right_elbow"],
    ["right_elbow", "right_wrist"], ["right_wrist", "right_index"],
    ["left_shoulder", "left_elbow"], ["left_elbow", "left_wrist"], ["left_shoulder", "left_hip"],
    ["right_shoulder", "right_hip"], ["left_hip", "right_hip"]];

  function View3D(canvas) {
    this.c = canvas;
    this.g = canvas.getContext("2d");
    this.yaw = -2.2; this.pitch = 0.55; this.dist = 2.6;
    this.target = [0.35, 0.0, 0.1];
    this.last = null;
    const self = this;
    let drag = null;
    canvas.addEventListener("pointerdown", (e) => { drag = [e.clientX, e.clientY];
      canvas.setPointerCapture(e.pointerId); });
    canvas.addEventListener("pointermove", (e) => {
      if (!drag) return;
      self.turn((e.clientX - drag[0]) * 0.01, (e.clientY - drag[1]) * 0.01);
      drag = [e.clientX, e.clientY];
    });
    canvas.addEventListener("pointerup", () => { drag = null; });
    canvas.addEventListener("wheel", (e) => { e.preventDefault(); self.zoom(e.deltaY > 0 ? 1.1 : 0.9); },
      { passive: false });
    canvas.addEventListener("keydown", (e) => {
      const k = e.key;
      if (k === "ArrowLeft") self.turn(-0.15, 0); else if (k === "ArrowRight") self.turn(0.15, 0);
      else if (k === "ArrowUp") self.turn(0, -0.1); else if (k === "ArrowDown") self.turn(0, 0.1);
      else if (k === "+" || k === "=") self.zoom(0.9); else if (k === "-") self.zoom(1.1);
      else return;
      e.preventDefault();
    });
  }
  View3D.prototype.turn = function (dyaw, dpitch) {
    this.yaw += dyaw;
    this.pitch = Math.max(0.05, Math.min(1.5, this.pitch + dpitch));
    if (this.last) this.draw(this.last[0], this.last[1]);
  };
  View3D.prototype.zoom = function (f) {
    this.dist = Math.max(0.8, Math.min(6, this.dist * f));
    if (this.last) this.draw(this.last[0], this.last[1]);
  };
  View3D.prototype.project = function (p) {
    // camera on a sphere around target; returns [x, y, depth]
    const cy = Math.cos(this.yaw), sy = Math.sin(this.yaw);
    const cp = Math.cos(this.pitch), sp = Math.sin(this.pitch);
    const eye = [this.target[0] + this.dist * cp * cy, this.target[1] + this.dist * cp * sy,
      this.target[2] + this.dist * sp];
    const f = [this.target[0] - eye[0], this.target[1] - eye[1], this.target[2] - eye[2]];
    const fl = Math.hypot(f[0], f[1], f[2]);
    f[0] /= fl; f[1] /= fl; f[2] /= fl;
    let r = [f[1], -f[0], 0];
    const rl = Math.hypot(r[0], r[1]) || 1;
    r = [r[0] / rl, r[1] / rl, 0];
    const u = [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]];
    const d = [p[0] - eye[0], p[1] - eye[1], p[2] - eye[2]];
    const x = d[0] * r[0] + d[1] * r[1] + d[2] * r[2];
    const y = d[0] * u[0] + d[1] * u[1] + d[2] * u[2];
    const z = d[0] * f[0] + d[1] * f[1] + d[2] * f[2];
    const s = this.c.height * 1.1 / Math.max(z, 0.05);
    return [this.c.width / 2 + x * s, this.c.height / 2 - y * s, z];
  };
  View3D.prototype.line = function (pts, colour, width) {
    const g = this.g;
    g.strokeStyle = colour; g.lineWidth = width;
    g.beginPath();
    pts.forEach((p, i) => { const q = this.project(p); if (i) g.lineTo(q[0], q[1]); else g.moveTo(q[0], q[1]); });
    g.stroke();
  };
  View3D.prototype.poly = function (pts, fill, stroke) {
    const g = this.g;
    g.beginPath();
    pts.forEach((p, i) => { const q = this.project(p); if (i) g.lineTo(q[0], q[1]); else g.moveTo(q[0], q[1]); });
    g.closePath();
    g.fillStyle = fill; g.fill();
    if (stroke) { g.strokeStyle = stroke; g.lineWidth = 1; g.stroke(); }
  };
  View3D.prototype.draw = function (s, header) {
    if (!s) return;
    this.last = [s, header];
    const g = this.g, W = this.c.width, H = this.c.height;
    g.clearRect(0, 0, W, H);
    const info = window.nmm && window.nmm.info;
    const tx = info && info.table ? info.table.x : [-0.22, 0.88];
    const ty = info && info.table ? info.table.y : [-0.72, 0.72];
    this.poly([[tx[0], ty[0], 0], [tx[1], ty[0], 0], [tx[1], ty[1], 0], [tx[0], ty[1], 0]],
      "#d7ccc8", "#8d6e63");
    // objects: boxes, farthest first
    const self = this;
    const pointed = header && header.overlay ? header.overlay.pointed : null;
    const selected = header ? header.selected : [];
    const objs = s.objects.slice().sort((a, b) => self.project(b.p)[2] - self.project(a.p)[2]);
    objs.forEach((o) => {
      const hw = o.w / 2, hh = o.h / 2, x = o.p[0], y = o.p[1], z = o.p[2];
      const c = COLOURS[o.colour] || "#bdbdbd";
      const edge = o.id === pointed ? "#ff6f00" : (selected.indexOf(o.id) >= 0 ? "#00838f" : "#333");
      const faces = [
        [[x - hw, y - hw, z - hh], [x + hw, y - hw, z - hh], [x + hw, y - hw, z + hh], [x - hw, y - hw, z + hh]],
        [[x - hw, y + hw, z - hh], [x + hw, y + hw, z - hh], [x + hw, y + hw, z + hh], [x - hw, y + hw, z + hh]],
        [[x - hw, y - hw, z - hh], [x - hw, y + hw, z - hh], [x - hw, y + hw, z + hh], [x - hw, y - hw, z + hh]],
        [[x + hw, y - hw, z - hh], [x + hw, y + hw, z - hh], [x + hw, y + hw, z + hh], [x + hw, y - hw, z + hh]],
        [[x - hw, y - hw, z + hh], [x + hw, y - hw, z + hh], [x + hw, y + hw, z + hh], [x - hw, y + hw, z + hh]]];
      faces.sort((a, b) => {
        const da = a.reduce((acc, p) => acc + self.project(p)[2], 0);
        const db = b.reduce((acc, p) => acc + self.project(p)[2], 0);
        return db - da;
      });
      faces.forEach((f) => self.poly(f, c, edge));
      if (o.id === pointed || selected.indexOf(o.id) >= 0) {
        const q = self.project([x, y, z + hh + 0.03]);
        g.fillStyle = edge; g.font = "bold 13px system-ui, sans-serif";
        g.fillText(o.id, q[0] - 20, q[1]);
      }
    });
    // robot arm: chain of link origins, then the fingers
    this.line(s.robot, "#37474f", 7);
    const fl = s.robot[s.robot.length - 1];
    s.fingers.forEach((f) => self.line([fl, f], "#546e7a", 4));
    s.robot.forEach((p) => { const q = self.project(p); g.fillStyle = "#263238";
      g.beginPath(); g.arc(q[0], q[1], 4, 0, 6.283); g.fill(); });
    // person
    const h = s.human;
    BONES.forEach(([a, b]) => { if (h[a] && h[b]) self.line([h[a], h[b]], "#2e7d32", 4); });
    if (h.nose) { const q = this.project(h.nose); g.fillStyle = "#2e7d32";
      g.beginPath(); g.arc(q[0], q[1], 9, 0, 6.283); g.fill(); }
    if (header && header.overlay && header.overlay.pointing) this.line(s.ray, "#d50000", 2);
  };
  window.View3D = View3D;
})();
