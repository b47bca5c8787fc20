(function () {
  "use strict";
  var SVGNS = "http://www.w3.org/2000/svg";
  var dataEl = document.getElementById("pio-report-data");
  var data = dataEl ? JSON.parse(dataEl.textContent) : { frames: {}, episodes: [], duration_s: 0 };
  var frames = data.frames || {};
  var state = document.getElementById("zoom-state");

  function niceTicks(lo, hi, count) {
    var raw = (hi - lo) / Math.max(count - 1, 1);
    var mag = Math.pow(10, Math.floor(Math.log10(raw)));
    var steps = [1, 2, 2.5, 5, 10], step = 10 * mag;
    for (var i = 0; i < steps.length; i++) { if (steps[i] * mag >= raw) { step = steps[i] * mag; break; } }
    var out = [];
    for (var t = Math.ceil(lo / step - 1e-9) * step; t <= hi + 1e-9 * step; t += step) {
      out.push(Math.abs(t) < 1e-12 * step ? 0 : t);
    }
    return out;
  }

  function label(v) {
    var s = Math.abs(v) >= 100 ? v.toFixed(0) : Math.abs(v) >= 10 ? v.toFixed(1) : v.toFixed(2);
    return String(parseFloat(s));
  }

  function el(name, attrs, text) {
    var e = document.createElementNS(SVGNS, name);
    Object.keys(attrs).forEach(function (k) { e.setAttribute(k, String(attrs[k])); });
    if (text !== undefined) { e.textContent = text; }
    return e;
  }

  function charts() {
    return Array.prototype.slice.call(document.querySelectorAll('svg[data-zoom="time"]'));
  }

  function apply(a, b) {
    charts().forEach(function (svg) {
      var f = frames[svg.id];
      if (!f) { return; }
      var u = function (x) { return f.left + (x - f.x0) / (f.x1 - f.x0) * f.width; };
      var s = (f.x1 - f.x0) / (b - a);
      var g = svg.querySelector("g.zoomable");
      if (g) { g.setAttribute("transform", "translate(" + (f.left - u(a) * s) + " 0) scale(" + s + " 1)"); }
      var frame = svg.querySelector("rect.frame");
      var ticks = svg.querySelector("g.xticks");
      if (!frame || !ticks) { return; }
      var top = parseFloat(frame.getAttribute("y")), ph = parseFloat(frame.getAttribute("height"));
      while (ticks.firstChild) { ticks.removeChild(ticks.firstChild); }
      niceTicks(a, b, 9).forEach(function (t) {
        var x = f.left + (t - a) / (b - a) * f.width;
        ticks.appendChild(el("line", { "class": "grid", x1: x, x2: x, y1: top, y2: top + ph }));
        ticks.appendChild(el("text", { "class": "tick", x: x, y: top + ph + 14, "text-anchor": "middle" }, label(t)));
      });
    });
    if (state) {
      var r = fullRange(), off = data.log_offset_s;
      var full = r && Math.abs(a - r[0]) < 1e-6 && Math.abs(b - r[1]) < 1e-6;
      var shown = "showing " + a.toFixed(1) + " s to " + b.toFixed(1) + " s";
      // the report's convention: t from the first sample, the log's clock beside it
      if (typeof off === "number" && isFinite(off)) {
        shown += " (log " + (a + off).toFixed(1) + " s to " + (b + off).toFixed(1) + " s)";
      }
      state.textContent = full ? "showing the whole log" : shown;
    }
  }

  function fullRange() {
    var keys = Object.keys(frames);
    if (!keys.length) { return null; }
    return [frames[keys[0]].x0, frames[keys[0]].x1];
  }

  function reset() { var r = fullRange(); if (r) { apply(r[0], r[1]); } }

  charts().forEach(function (svg) {
    var f = frames[svg.id];
    if (!f) { return; }
    var cur = null, start = null, sel = null;
    function toData(evt) {
      var pt = svg.createSVGPoint();
      pt.x = evt.clientX; pt.y = evt.clientY;
      var p = pt.matrixTransform(svg.getScreenCTM().inverse());
      return p.x;
    }
    function currentRange() {
      var g = svg.querySelector("g.zoomable"), t = g && g.transform.baseVal.consolidate();
      if (!t) { return [f.x0, f.x1]; }
      var m = t.matrix, px2x = function (px) { return f.x0 + ((px - m.e) / m.a - f.left) / f.width * (f.x1 - f.x0); };
      return [px2x(f.left), px2x(f.left + f.width)];
    }
    svg.addEventListener("mousedown", function (evt) {
      start = toData(evt);
      if (start < f.left || start > f.left + f.width) { start = null; return; }
      cur = currentRange();
      var frame = svg.querySelector("rect.frame");
      sel = el("rect", { "class": "sel", x: start, y: frame.getAttribute("y"), width: 0, height: frame.getAttribute("height") });
      svg.appendChild(sel);
      evt.preventDefault();
    });
    svg.addEventListener("mousemove", function (evt) {
      if (start === null || !sel) { return; }
      var x = Math.max(f.left, Math.min(f.left + f.width, toData(evt)));
      sel.setAttribute("x", Math.min(start, x)); sel.setAttribute("width", Math.abs(x - start));
    });
    function finish(evt) {
      if (start === null) { return; }
      var x = Math.max(f.left, Math.min(f.left + f.width, toData(evt)));
      if (sel) { svg.removeChild(sel); sel = null; }
      if (Math.abs(x - start) > 4) {
        var toX = function (px) { return cur[0] + (px - f.left) / f.width * (cur[1] - cur[0]); };
        apply(toX(Math.min(start, x)), toX(Math.max(start, x)));
      }
      start = null;
    }
    svg.addEventListener("mouseup", finish);
    svg.addEventListener("mouseleave", finish);
    svg.addEventListener("dblclick", reset);
  });

  Array.prototype.slice.call(document.querySelectorAll("button.zoom-ep")).forEach(function (btn) {
    btn.addEventListener("click", function () {
      var ep = (data.episodes || [])[parseInt(btn.getAttribute("data-ep"), 10)];
      var r = fullRange();
      if (!ep || !r) { return; }
      var pad = Math.max(0.25 * (ep[1] - ep[0]), 2);
      apply(Math.max(r[0], ep[0] - pad), Math.min(r[1], ep[1] + pad));
      var th = document.getElementById("time-histories");
      if (th) { th.scrollIntoView(); }
    });
  });
  var resetBtn = document.getElementById("zoom-reset");
  if (resetBtn) { resetBtn.addEventListener("click", reset); }

  // a link such as report.html#t=50-90 opens the time histories zoomed to 50-90 s
  var m = /^#t=([0-9]+(?:\.[0-9]+)?)-([0-9]+(?:\.[0-9]+)?)$/.exec(window.location.hash || "");
  if (m) {
    var a = parseFloat(m[1]), b = parseFloat(m[2]);
    if (isFinite(a) && isFinite(b) && b > a) { apply(a, b); }
  }

  document.documentElement.setAttribute("data-report-script", "ran");
})();
