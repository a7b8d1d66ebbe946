// uPlot wrappers: a line chart over iterations and a bar chart over labelled categories. Both
// size to their container and redraw on resize.

import uPlot from "uplot";

const COLORS = ["#2f6fed", "#1f9d55", "#d64545", "#c98a00", "#7a4fd6", "#0f8a8a"];

function sized(el, make) {
  const width = () => Math.max(280, el.clientWidth || 600);
  const plot = make(width());
  const ro = new ResizeObserver(() => plot.setSize({ width: width(), height: plot.height }));
  ro.observe(el);
  return { plot, destroy: () => { ro.disconnect(); plot.destroy(); } };
}

const pctAxis = { values: (u, ticks) => ticks.map((v) => `${Math.round(v * 100)}%`), size: 52 };

/** series: [{label, values: [fraction|null]}]; xs: iteration numbers. */
export function lineChart(el, { xs, series, xLabel = "iteration", height = 240 }) {
  return sized(el, (width) => new uPlot({
    width, height,
    scales: { x: { time: false }, y: { range: [0, 1] } },
    axes: [{ label: xLabel, values: (u, t) => t.map((v) => (Number.isInteger(v) ? v : "")) }, pctAxis],
    series: [{ label: xLabel }, ...series.map((s, i) => ({
      label: s.label, stroke: s.color || COLORS[i % COLORS.length], width: 2,
      points: { size: 7, fill: s.color || COLORS[i % COLORS.length] },
      value: (u, v) => (v == null ? "—" : `${(v * 100).toFixed(1)}%`),
    }))],
  }, [xs, ...series.map((s) => s.values)], el));
}

/** labels: category names; series as in lineChart. */
export function barChart(el, { labels, series, height = 240 }) {
  const xs = labels.map((_, i) => i);
  const bars = uPlot.paths.bars({ size: [0.7 / Math.max(1, series.length), 60] });
  return sized(el, (width) => new uPlot({
    width, height,
    scales: { x: { time: false, range: [-0.5, labels.length - 0.5] }, y: { range: [0, 1] } },
    axes: [{ values: (u, t) => t.map((v) => labels[v] ?? ""), splits: () => xs, gap: 4 }, pctAxis],
    legend: { show: series.length > 1 },
    series: [{ label: "", value: (u, v) => labels[v] ?? "" }, ...series.map((s, i) => ({
      label: s.label, fill: COLORS[i % COLORS.length] + "cc", stroke: COLORS[i % COLORS.length],
      paths: bars, points: { show: false },
      value: (u, v) => (v == null ? "—" : `${(v * 100).toFixed(1)}%`),
    }))],
  }, [xs, ...series.map((s) => s.values)], el));
}

/** Grouped bars of counts: labels on x, one series per group ({label, values: [count]}). */
export function countChart(el, { labels, series, height = 240 }) {
  const xs = labels.map((_, i) => i);
  const bars = uPlot.paths.bars({ size: [0.8 / Math.max(1, series.length), 60] });
  const most = Math.max(1, ...series.flatMap((s) => s.values));
  return sized(el, (width) => new uPlot({
    width, height,
    scales: { x: { time: false, range: [-0.5, labels.length - 0.5] }, y: { range: [0, most * 1.1] } },
    axes: [{ values: (u, t) => t.map((v) => labels[v] ?? ""), splits: () => xs, gap: 4 },
      { values: (u, t) => t.map((v) => (Number.isInteger(v) ? v : "")), size: 44 }],
    series: [{ label: "", value: (u, v) => labels[v] ?? "" }, ...series.map((s, i) => ({
      label: s.label, fill: COLORS[i % COLORS.length] + "cc", stroke: COLORS[i % COLORS.length],
      paths: bars, points: { show: false },
      value: (u, v) => (v == null ? "—" : String(v)),
    }))],
  }, [xs, ...series.map((s) => s.values)], el));
}
