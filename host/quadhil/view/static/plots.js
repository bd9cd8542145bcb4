// Live plots: a chosen state against its setpoint over the last SPAN_S seconds of run time.
import uPlot from "uplot";

const SPAN_S = 20;

// The rows received (run-log columns, SI), trimmed to the plotted span; all plots share it, so
// switching a plot to another state shows that state's history at once.
export class History {
  constructor(columns) {
    this.index = Object.fromEntries(columns.map((c, i) => [c, i]));
    this.rows = [];
  }

  push(row) {
    const t = row[0];
    if (this.rows.length && t < this.rows[this.rows.length - 1][0]) this.rows = [];  // new run
    this.rows.push(row);
    let drop = 0;
    while (this.rows[drop][0] < t - SPAN_S) drop++;
    if (drop) this.rows.splice(0, drop);
  }

  column(name, k = 1) {
    const i = this.index[name];
    return this.rows.map((r) => (r[i] === null ? null : r[i] * k));
  }
}

export class LivePlot {
  // choices: {axis: [state column, setpoint column]}, as runlog.AXIS_COLUMNS.
  constructor(el, history, choices, initial) {
    this.history = history;
    this.choices = choices;
    this.select = document.createElement("select");
    this.select.append(...Object.keys(choices).map((a) => new Option(a, a, false, a === initial)));
    this.select.onchange = () => this._build();
    this.box = document.createElement("div");
    el.append(this.select, this.box);
    new ResizeObserver(() => this.u?.setSize(this._size())).observe(el);
    this._build();
  }

  _size() {
    return { width: Math.max(this.box.clientWidth, 200), height: 190 };
  }

  _build() {
    this.u?.destroy();
    const [state] = this.choices[this.select.value];
    this.k = state.endsWith("_rad") ? 180 / Math.PI : 1;
    const unit = this.k === 1 ? (state === "z_m" ? "m (down)" : "m") : "deg";
    this.u = new uPlot({
      ...this._size(),
      scales: { x: { time: false } },
      axes: [{ label: "t s" }, { label: `${this.select.value} ${unit}` }],
      series: [{ label: "t" },
               { label: this.select.value, stroke: "#2e6fd1", width: 1.5 },
               { label: "setpoint", stroke: "#c0392b", width: 1.2, dash: [6, 4] }],
      legend: { live: false },
    }, [[], [], []], this.box);
  }

  redraw() {
    const [state, sp] = this.choices[this.select.value];
    this.u.setData([this.history.column("t_s"), this.history.column(state, this.k),
                    this.history.column(sp, this.k)]);
  }
}
