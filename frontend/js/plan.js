// The planner's polylines from the live "plan" message, drawn in the robot frame
// ([x_right_m, y_forward_m], forward = up): candidates, fused branches, the chosen path, the goal.

const STYLE = {
  bg: "#0d1117",
  grid: "rgba(255,255,255,0.08)",
  text: "#c9d3dd",
  cand: "rgba(176,190,197,0.35)",
  fused: "#42a5f5",
  chosen: "#ff9800",
  goal: "#66bb6a",
};

export function drawPlan(canvas, plan) {
  const dpr = window.devicePixelRatio || 1;
  const rect = canvas.getBoundingClientRect();
  const w = Math.max(1, rect.width);
  const h = Math.max(1, rect.height);
  if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(h * dpr);
  }
  const ctx = canvas.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.fillStyle = STYLE.bg;
  ctx.fillRect(0, 0, w, h);

  // Extent: the planning window (8 m ahead, ±4 m) grown to whatever the paths reach.
  let ahead = 8;
  let side = 4;
  const lines = plan ? [...(plan.candidates || []), ...(plan.branches || []), plan.chosen || []] : [];
  for (const line of lines) {
    for (const p of line || []) {
      if (!Array.isArray(p)) continue;
      ahead = Math.max(ahead, p[1] || 0);
      side = Math.max(side, Math.abs(p[0] || 0));
    }
  }
  ahead = Math.min(ahead, 30);
  side = Math.min(side, 15);
  const pad = 10;
  const scale = Math.min((w - 2 * pad) / (2 * side), (h - 2 * pad) / ahead);
  const ox = w / 2;
  const oy = h - pad;
  const px = ([x, y]) => [ox + x * scale, oy - y * scale];

  ctx.strokeStyle = STYLE.grid;
  ctx.lineWidth = 1;
  for (let y = 0; y <= ahead; y += 1) {
    const [, yy] = px([0, y]);
    ctx.beginPath();
    ctx.moveTo(0, yy);
    ctx.lineTo(w, yy);
    ctx.stroke();
  }
  for (let x = -Math.floor(side); x <= side; x += 1) {
    const [xx] = px([x, 0]);
    ctx.beginPath();
    ctx.moveTo(xx, 0);
    ctx.lineTo(xx, h);
    ctx.stroke();
  }
  ctx.fillStyle = STYLE.text;
  ctx.font = "10px system-ui, sans-serif";
  ctx.fillText("1 m grid · robot frame", 6, 13);

  const stroke = (line, color, width) => {
    if (!line || line.length < 2) return;
    ctx.beginPath();
    line.forEach((p, i) => {
      const [x, y] = px(p);
      if (i === 0) ctx.moveTo(x, y);
      else ctx.lineTo(x, y);
    });
    ctx.strokeStyle = color;
    ctx.lineWidth = width;
    ctx.stroke();
  };

  if (plan) {
    for (const c of plan.candidates || []) stroke(c, STYLE.cand, 1);
    for (const b of plan.branches || []) stroke(b, STYLE.fused, 2.5);
    stroke(plan.chosen, STYLE.chosen, 4);
    if (Array.isArray(plan.goal_xy_m)) {
      const [gx, gy] = plan.goal_xy_m;
      const inside = Math.abs(gx) <= side && gy >= 0 && gy <= ahead;
      if (inside) {
        const [x, y] = px([gx, gy]);
        ctx.beginPath();
        ctx.arc(x, y, 6, 0, 2 * Math.PI);
        ctx.strokeStyle = STYLE.goal;
        ctx.lineWidth = 2;
        ctx.stroke();
      } else {
        // an arrow at the edge in the goal's direction
        const ang = Math.atan2(gy, gx);
        const r = Math.min(w / 2 - pad, h - 2 * pad) * 0.9;
        const x = ox + Math.cos(ang) * r;
        const y = oy - Math.sin(ang) * r;
        ctx.save();
        ctx.translate(x, y);
        ctx.rotate(-ang);
        ctx.beginPath();
        ctx.moveTo(9, 0);
        ctx.lineTo(-6, 6);
        ctx.lineTo(-6, -6);
        ctx.closePath();
        ctx.fillStyle = STYLE.goal;
        ctx.fill();
        ctx.restore();
      }
      ctx.fillStyle = STYLE.goal;
      ctx.fillText(`goal ${Math.hypot(gx, gy).toFixed(1)} m`, w - 80, 13);
    }
    if (plan.status && plan.status !== "ok") {
      ctx.fillStyle = "#ef5350";
      ctx.font = "bold 14px system-ui, sans-serif";
      ctx.fillText(plan.status.toUpperCase().replace("_", " "), 8, 32);
    }
  } else {
    ctx.fillStyle = STYLE.text;
    ctx.fillText("waiting for a plan…", 8, 32);
  }
  // the robot
  ctx.beginPath();
  ctx.moveTo(ox, oy - 10);
  ctx.lineTo(ox - 6, oy + 2);
  ctx.lineTo(ox + 6, oy + 2);
  ctx.closePath();
  ctx.fillStyle = "#fff";
  ctx.fill();
}

/** Robot-frame polyline -> ENU, given the robot pose (yaw: ENU, 0 = east, CCW). */
export function robotToEnu(line, pose) {
  if (!line || !pose) return null;
  const c = Math.cos(pose.yaw);
  const s = Math.sin(pose.yaw);
  // forward = (c, s); right = (s, -c)
  return line.map(([x, y]) => [pose.e + y * c + x * s, pose.n + y * s - x * c]);
}
