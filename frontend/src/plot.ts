// Plots with uPlot (canvas; drag to zoom, double-click to reset, the legend reads the values
// under the cursor). Each plot is a <figure> with a caption, sized to its container.

import uPlot from "uplot";

export interface Series {
  label: string;
  values: (number | null)[];
  dash?: boolean;
  /** Index into the palette (default: the series' own index), so a comparison can share it. */
  colour?: number;
  /** `points`: markers only (a scatter); `both`: a line with markers. Default: a line. */
  marks?: "points" | "both";
  /** Draw the line across missing values (series joined from several x grids). */
  spanGaps?: boolean;
}

const COLOURS = ["#1f5fa8", "#c0392b", "#2e8b57", "#8e44ad", "#d68910", "#117a8b", "#7f8c8d", "#a04000", "#273746", "#b03a2e"];

const live = new Set<uPlot>();

/** The x-axis labels of each plot, longest first: the longest that fits is drawn. */
const xLabels = new WeakMap<uPlot, string[]>();

/** uPlot's axis label font (its default), to measure labels with. */
const LABEL_FONT = 'bold 12px system-ui, -apple-system, "Segoe UI", Roboto, "Helvetica Neue", Arial, "Noto Sans", sans-serif';
/** Width of the y axis, beside the plot area. */
const Y_AXIS = 64;
let measure: CanvasRenderingContext2D | null = null;

/**
 * The first of `labels` that fits a plot `width` px wide, else the last. uPlot draws the x
 * label on its canvas centred under the plot area and cuts what overflows: at a phone's
 * width a long label lost both its ends.
 */
function fittingLabel(labels: string[], width: number): string {
  measure ??= document.createElement("canvas").getContext("2d");
  if (!measure) return labels[labels.length - 1];
  measure.font = LABEL_FONT;
  const room = width - Y_AXIS - 16;
  return labels.find((l) => measure!.measureText(l).width <= room) ?? labels[labels.length - 1];
}

/** Destroys the plots under `parent` and empties it. */
export function clearPlots(parent: HTMLElement): void {
  for (const u of [...live]) {
    if (parent.contains(u.root)) {
      u.destroy();
      live.delete(u);
    }
  }
  parent.replaceChildren();
}

function widthOf(el: HTMLElement): number {
  return Math.max(260, Math.floor(el.clientWidth || el.parentElement?.clientWidth || 600));
}

export interface PlotSpec {
  title: string;
  xLabel: string;
  /** A shorter x label, drawn when `xLabel` does not fit the plot's width (a phone's). */
  xLabelShort?: string;
  yLabel: string;
  x: number[];
  series: Series[];
  /** The y range shown, instead of the data's: what leaves it runs off the plot. */
  yRange?: [number, number];
  /** The x range shown first (a double-click shows all of `x`). */
  xWindow?: [number, number];
}

/**
 * Plots, each in a captioned figure appended to `parent`. Every figure is in the layout before
 * the first plot is sized, so each takes its final width (the grid shares the row among them).
 */
export function plots(parent: HTMLElement, specs: PlotSpec[]): uPlot[] {
  const figures = specs.map((spec) => {
    const figure = document.createElement("figure");
    figure.className = "plot";
    const caption = document.createElement("figcaption");
    caption.textContent = spec.title;
    figure.append(caption);
    parent.append(figure);
    return figure;
  });
  return specs.map((spec, i) => plotInto(figures[i], spec));
}

/** One plot in `figure`. */
function plotInto(figure: HTMLElement, { title, xLabel, xLabelShort, yLabel, x, series, yRange, xWindow }: PlotSpec): uPlot {
  const fmt = (v: number | null) => (v === null || v === undefined ? "–" : format(v));
  const width = widthOf(figure);
  const labels = xLabelShort ? [xLabel, xLabelShort] : [xLabel];
  const opts: uPlot.Options = {
    width,
    height: 240,
    scales: { x: { time: false }, ...(yRange ? { y: { auto: false, range: yRange } } : {}) },
    cursor: { drag: { x: true, y: false } },
    // The ranges shown, on the figure: what a zoom changed, readable without the canvas.
    hooks: {
      setScale: [
        (u: uPlot, key: string) => {
          if (key !== "x" && key !== "y") return;
          figure.dataset[`${key}Min`] = String(u.scales[key].min);
          figure.dataset[`${key}Max`] = String(u.scales[key].max);
        },
      ],
    },
    axes: [
      { label: fittingLabel(labels, width), size: 44 },
      { label: yLabel, size: 64, values: (_u, ticks) => ticks.map((t) => format(t)) },
    ],
    series: [
      // The legend reads x beside the series: the short label, when there is one, fits a phone.
      { label: xLabelShort ?? xLabel, value: (_u, v) => fmt(v) },
      ...series.map((s, i): uPlot.Series => {
        const colour = COLOURS[(s.colour ?? i) % COLOURS.length];
        return {
          label: s.label,
          stroke: colour,
          width: 1.5,
          dash: s.dash ? [6, 4] : undefined,
          value: (_u: uPlot, v: number | null) => fmt(v),
          spanGaps: s.spanGaps ?? false,
          ...(s.marks === "points" ? { paths: () => null, points: { show: true, size: 7, fill: colour, stroke: colour } } : {}),
          ...(s.marks === "both" ? { points: { show: true, size: 5, fill: colour, stroke: colour } } : {}),
        };
      }),
    ],
  };
  const data = [x, ...series.map((s) => s.values)] as uPlot.AlignedData;
  const u = new uPlot(opts, data, figure);
  xLabels.set(u, labels);
  // In one batch with uPlot's own first fit of x to the data, which it would otherwise commit
  // later, over this range.
  if (xWindow) u.batch(() => u.setScale("x", { min: xWindow[0], max: xWindow[1] }));
  u.root.setAttribute("role", "img");
  u.root.setAttribute("aria-label", `${title}: ${series.map((s) => s.label).join(", ")} against ${xLabel}`);
  live.add(u);
  return u;
}

/** Keeps the plots as wide as their figures. */
export function watchSizes(): void {
  let pending = false;
  window.addEventListener("resize", () => {
    if (pending) return;
    pending = true;
    requestAnimationFrame(() => {
      pending = false;
      for (const u of live) {
        const fig = u.root.parentElement;
        if (!fig) continue;
        const width = widthOf(fig);
        const labels = xLabels.get(u);
        if (labels) u.axes[0].label = fittingLabel(labels, width);
        u.setSize({ width, height: 240 });
      }
    });
  });
}

/** A number in at most six significant digits, exponent form far from 1. */
export function format(v: number): string {
  if (!Number.isFinite(v)) return String(v);
  if (v === 0) return "0";
  const a = Math.abs(v);
  if (a >= 1e-3 && a < 1e6) return String(Number(v.toPrecision(6)));
  return v.toExponential(5).replace(/\.?0+e/, "e");
}
