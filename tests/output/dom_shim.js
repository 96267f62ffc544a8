// A minimal DOM for running report.html's inline script under node (tests/output/test_report_html.py): just
// what the script calls. Reads the page's JSON and script from stdin as {"data": ..., "script": ...}; prints a
// summary of what the script built, or the error it threw.
const input = JSON.parse(require('fs').readFileSync(0, 'utf8'));
class Node {
  constructor(tag) { this.tag = tag; this.attrs = {}; this.children = []; this.style = {}; this.listeners = {};
    this.textContent = ''; }
  setAttribute(k, v) { if (v === undefined || (typeof v === 'number' && !isFinite(v))) throw new Error(`${this.tag}.${k} = ${v}`);
    this.attrs[k] = String(v); }
  appendChild(c) { this.children.push(c); return c; }
  removeChild(c) { this.children.splice(this.children.indexOf(c), 1); return c; }
  get firstChild() { return this.children[0] || null; }
  addEventListener(type, fn) { (this.listeners[type] = this.listeners[type] || []).push(fn); }
  getBoundingClientRect() { return { left: 0, top: 0, width: 1000, height: 300 }; }
  fire(type, ev) { for (const fn of this.listeners[type] || []) fn(Object.assign({ preventDefault() {} }, ev)); }
}
const root = new Node('div');
global.document = {
  createElementNS: (_ns, tag) => new Node(tag), createElement: tag => new Node(tag),
  getElementById: id => id === 'charts' ? root : { textContent: JSON.stringify(input.data) },
};
global.window = new Node('window');
const summary = c => c.children.filter(n => n.tag === 'svg').map(svg => ({
  paths: svg.children.filter(n => n.tag === 'path').map(p => p.attrs.d.length),
  rects: svg.children.filter(n => n.tag === 'rect').length,
  texts: svg.children.filter(n => n.tag === 'text').map(n => String(n.textContent)) }))[0];
try {
  new Function(input.script)();
  const before = root.children.map(summary);
  const svg0 = root.children[0].children.find(n => n.tag === 'svg');
  svg0.fire('wheel', { clientX: 500, deltaY: -1 });  // zoom in at the middle, then pan, then reset
  svg0.fire('mousedown', { clientX: 500 }); svg0.fire('mousemove', { clientX: 400 }); window.fire('mouseup', {});
  const zoomed = summary(root.children[0]);
  svg0.fire('dblclick', {});
  console.log(JSON.stringify({ charts: before, zoomed, reset: summary(root.children[0]) }));
} catch (e) { console.log(JSON.stringify({ error: String(e && e.stack || e) })); }
