// Measures a page as Chromium laid it out and writes what it found as JSON
// into <pre id="taskframe-check">, which `chromium --dump-dom` prints.
// Read by tests/browser.rs: the checks themselves are asserted there.
(function () {
  function box(e) {
    const r = e.getBoundingClientRect();
    return { x0: r.left + scrollX, y0: r.top + scrollY, x1: r.right + scrollX, y1: r.bottom + scrollY };
  }
  const svgs = [...document.querySelectorAll("svg")].map((svg, i) => {
    const b = box(svg);
    const texts = [...svg.querySelectorAll("text")]
      .map((t) => ({ text: t.textContent.trim(), box: box(t), size: parseFloat(getComputedStyle(t).fontSize) }))
      .filter((t) => t.text.trim() !== "");
    // the text's size as drawn: the font size scaled with the figure
    const scale = b.x1 > b.x0 ? (b.x1 - b.x0) / (svg.viewBox.baseVal.width || (b.x1 - b.x0)) : 1;
    return { index: i, box: b, scale, texts };
  });
  const out = {
    viewport: innerWidth,
    scroll_width: document.documentElement.scrollWidth,
    body_font_px: parseFloat(getComputedStyle(document.body).fontSize),
    svgs,
  };
  const pre = document.createElement("pre");
  pre.id = "taskframe-check";
  pre.hidden = true;
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
})();
