// run the report's chart script on stubbed DOM and Dygraph; print what it would draw
const fs = require('fs');
const [specFile, scriptFile] = process.argv.slice(2);
const specsText = fs.readFileSync(specFile, 'utf8');
const specs = JSON.parse(specsText);
const drawn = [];
const els = specs.map((_, i) => ({dataset: {chart: String(i)}, nextElementSibling: {}}));
const details = {open: true, addEventListener() {}, querySelectorAll: () => els};
global.document = {
  getElementById: () => ({textContent: specsText}),
  documentElement: {classList: {add() {}, remove() { drawn.push('fallback'); }}},
  querySelectorAll: (sel) => (sel === 'details.charts' ? [details] : []),
};
global.Dygraph = function (el, rows, opts) {
  drawn.push({chart: +el.dataset.chart, rows, labels: opts.labels, title: opts.title,
              window: opts.dateWindow});
  this.ready = (f) => f();
  this.setAnnotations = (a) => { drawn[drawn.length - 1].notes = a; };
  this.visibility = () => opts.labels.slice(1).map(() => true);
  this.setVisibility = () => {};
};
eval(fs.readFileSync(scriptFile, 'utf8'));
setTimeout(() => process.stdout.write(JSON.stringify(drawn)), 200);
