// The common rigid motion of the swarm between two ticks (a 2-D Procrustes/Kabsch fit without
// reflection), so that the console judges a robot's motion relative to the swarm: the
// anchor-free estimate's frame drifts and turns from tick to tick. No build step: globals.
"use strict";

// A rigid transform p -> R p + t, R = [[c, -s], [s, c]].
const RIGID_IDENTITY = Object.freeze({ c: 1, s: 0, tx: 0, ty: 0 });

// The rotation and translation that best map `from` onto `to` (least squares over the ids in
// both; Maps id -> [x, y]), or null with fewer than 3 such ids.
function rigidFit(from, to) {
  let n = 0, fx = 0, fy = 0, tx = 0, ty = 0;
  for (const [id, p] of from) {
    const q = to.get(id);
    if (q === undefined) continue;
    n++; fx += p[0]; fy += p[1]; tx += q[0]; ty += q[1];
  }
  if (n < 3) return null;
  fx /= n; fy /= n; tx /= n; ty /= n;
  let dot = 0, cross = 0;
  for (const [id, p] of from) {
    const q = to.get(id);
    if (q === undefined) continue;
    const ax = p[0] - fx, ay = p[1] - fy, bx = q[0] - tx, by = q[1] - ty;
    dot += ax * bx + ay * by; cross += ax * by - ay * bx;
  }
  const a = Math.atan2(cross, dot), c = Math.cos(a), s = Math.sin(a);
  return { c, s, tx: tx - (c * fx - s * fy), ty: ty - (s * fx + c * fy) };
}

// outer after inner: p -> outer(inner(p)).
function rigidThen(inner, outer) {
  return {
    c: outer.c * inner.c - outer.s * inner.s,
    s: outer.s * inner.c + outer.c * inner.s,
    tx: outer.c * inner.tx - outer.s * inner.ty + outer.tx,
    ty: outer.s * inner.tx + outer.c * inner.ty + outer.ty,
  };
}

function rigidApply(T, x, y) { return [T.c * x - T.s * y + T.tx, T.s * x + T.c * y + T.ty]; }

// The inverse transform: R^T (p - t).
function rigidInverse(T) {
  return { c: T.c, s: -T.s, tx: -(T.c * T.tx + T.s * T.ty), ty: T.s * T.tx - T.c * T.ty };
}

if (typeof module !== "undefined") module.exports = { RIGID_IDENTITY, rigidFit, rigidThen, rigidApply, rigidInverse };
