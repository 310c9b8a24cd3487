// tfl-harness report: draws the figures (plotly.js, beside this file) and makes tables sortable
// and filterable. No network: everything it uses is in the report's folder.
(function () {
  "use strict";
  function draw(el) {
    if (el.dataset.drawn) return;
    el.dataset.drawn = "1";
    var source = document.getElementById(el.dataset.fig);
    var fig = JSON.parse(source.textContent);
    window.Plotly.newPlot(el, fig.data, fig.layout, {
      responsive: true, displaylogo: false, showLink: false, showSendToCloud: false,
      toImageButtonOptions: { format: "png", filename: el.dataset.fig, scale: 2 }
    });
    // a point that carries a page (customdata: its relative address) opens it on a click
    if (el.on) {
      el.on("plotly_click", function (event) {
        var p = event && event.points && event.points[0];
        if (p && typeof p.customdata === "string" && p.customdata) window.location.href = p.customdata;
      });
    }
  }
  function figures() {
    var els = Array.prototype.slice.call(document.querySelectorAll("div.fig[data-fig]"));
    if (!window.Plotly) {
      els.forEach(function (el) { el.textContent = "plotly.js did not load: the figure cannot be drawn."; });
      throw new Error("plotly.js did not load");
    }
    // every figure at once, as the page loads: a screenshot, a print or a reader who jumps to
    // the end finds each drawn (a page has at most a few dozen; a long suite's runs get a page each)
    els.forEach(draw);
  }
  function cellValue(row, i) {
    var cell = row.cells[i];
    if (!cell) return "";
    var v = cell.dataset.sort !== undefined ? cell.dataset.sort : cell.textContent.trim();
    var n = parseFloat(v);
    return (v !== "" && !isNaN(n) && isFinite(v)) ? n : v.toLowerCase();
  }
  function sortable(table) {
    var heads = table.tHead ? table.tHead.rows[0].cells : [];
    Array.prototype.forEach.call(heads, function (th, i) {
      th.title = "sort by " + th.textContent.trim();
      th.addEventListener("click", function () {
        var body = table.tBodies[0];
        var rows = Array.prototype.slice.call(body.rows);
        var up = th.dataset.dir !== "up";
        Array.prototype.forEach.call(heads, function (h) { delete h.dataset.dir; });
        th.dataset.dir = up ? "up" : "down";
        rows.sort(function (a, b) {
          var x = cellValue(a, i), y = cellValue(b, i);
          if (typeof x === typeof y) return (x < y ? -1 : x > y ? 1 : 0) * (up ? 1 : -1);
          return (typeof x === "number" ? -1 : 1) * (up ? 1 : -1);
        });
        rows.forEach(function (r) { body.appendChild(r); });
      });
    });
  }
  function filterable(input) {
    var table = document.getElementById(input.dataset.filter);
    var only = document.getElementById(input.dataset.filter + "-failing");
    var count = document.getElementById(input.dataset.filter + "-count");
    function apply() {
      var words = input.value.toLowerCase().split(/\s+/).filter(Boolean);
      var shown = 0;
      Array.prototype.forEach.call(table.tBodies[0].rows, function (r) {
        var text = r.textContent.toLowerCase();
        var ok = words.every(function (w) { return text.indexOf(w) >= 0; });
        if (only && only.checked) ok = ok && r.classList.contains("fail");
        r.style.display = ok ? "" : "none";
        if (ok) shown += 1;
      });
      if (count) count.textContent = shown + " of " + table.tBodies[0].rows.length + " rows shown";
    }
    input.addEventListener("input", apply);
    if (only) only.addEventListener("change", apply);
    apply();
  }
  // every figure now, not as it scrolls into view (printing, screenshots, tests)
  window.tflReport = {
    drawAll: function () {
      var els = document.querySelectorAll("div.fig[data-fig]");
      Array.prototype.forEach.call(els, draw);
      return els.length;
    }
  };
  window.addEventListener("beforeprint", window.tflReport.drawAll);
  document.addEventListener("DOMContentLoaded", function () {
    Array.prototype.forEach.call(document.querySelectorAll("table.sortable"), sortable);
    Array.prototype.forEach.call(document.querySelectorAll("input[data-filter]"), filterable);
    figures();
    document.body.dataset.ready = "1";
  });
})();
