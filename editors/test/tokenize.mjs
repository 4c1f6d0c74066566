// Tokenizes .task files with VS Code's own TextMate engine (vscode-textmate,
// vscode-oniguruma) and checks the scopes against taskframe's parse tree.
//
//   node tokenize.mjs EXPECT_DIR
//
// EXPECT_DIR holds, per file, `NAME.json`: {"text": ..., "tokens": [{"line",
// "col" (UTF-16), "len", "kind"}]}, written by tests/textmate.rs from
// `taskframe::syntax::tokens`. Each keyword, number, unit, string, comment
// and property key of the parse tree must carry the matching scope, and no
// text outside a comment or string may be scoped as one. Exit 1 on a
// mismatch, listing them.
import fs from "node:fs";
import path from "node:path";
import { createRequire } from "node:module";
const require = createRequire(import.meta.url);
const vsctm = require("vscode-textmate");
const oniguruma = require("vscode-oniguruma");

const here = path.dirname(new URL(import.meta.url).pathname);
const wasm = fs.readFileSync(path.join(here, "node_modules/vscode-oniguruma/release/onig.wasm")).buffer;
await oniguruma.loadWASM(wasm);
const registry = new vsctm.Registry({
  onigLib: Promise.resolve({
    createOnigScanner: (p) => new oniguruma.OnigScanner(p),
    createOnigString: (s) => new oniguruma.OnigString(s),
  }),
  loadGrammar: async () =>
    vsctm.parseRawGrammar(
      fs.readFileSync(path.join(here, "../taskframe.tmLanguage.json"), "utf8"),
      "taskframe.tmLanguage.json",
    ),
});
const grammar = await registry.loadGrammar("source.taskframe");

const want = {
  Keyword: ["keyword", "storage.type", "support.function"],
  Number: ["constant.numeric", "keyword.other.factor"],
  Unit: ["keyword.other.unit"],
  String: ["string"],
  Comment: ["comment"],
  Property: ["variable.other.property", "storage.type", "keyword"],
};

const dir = process.argv[2];
let faults = [];
let checked = 0;
for (const name of fs.readdirSync(dir).filter((n) => n.endsWith(".json")).sort()) {
  const { text, tokens } = JSON.parse(fs.readFileSync(path.join(dir, name), "utf8"));
  const lines = text.split("\n");
  let stack = vsctm.INITIAL;
  const scoped = lines.map((line) => {
    const r = grammar.tokenizeLine(line, stack);
    stack = r.ruleStack;
    return r.tokens;
  });
  const scopesAt = (line, col) => {
    const t = scoped[line].find((t) => t.startIndex <= col && col < t.endIndex);
    return t ? t.scopes : [];
  };
  for (const tok of tokens) {
    const prefixes = want[tok.kind];
    if (!prefixes) continue;
    checked++;
    for (let c = tok.col; c < tok.col + tok.len; c++) {
      const scopes = scopesAt(tok.line, c);
      if (!scopes.some((s) => prefixes.some((p) => s.startsWith(p)))) {
        const word = lines[tok.line].slice(tok.col, tok.col + tok.len);
        faults.push(`${name} ${tok.line + 1}:${tok.col + 1} ${tok.kind} \`${word}\` scoped ${scopes.slice(1).join(" ") || "(none)"}`);
        break;
      }
    }
  }
  // the reverse: a comment, string or number scope only where the parse tree has one
  const covered = new Set();
  for (const tok of tokens) {
    if (["Comment", "String", "Number"].includes(tok.kind)) {
      for (let c = tok.col; c < tok.col + tok.len; c++) covered.add(`${tok.line}:${c}`);
    }
  }
  scoped.forEach((ts, line) => {
    for (const t of ts) {
      const s = t.scopes[t.scopes.length - 1];
      if (!/^(comment|string|constant\.numeric)/.test(s)) continue;
      for (let c = t.startIndex; c < t.endIndex; c++) {
        if (!covered.has(`${line}:${c}`) && lines[line][c].trim() !== "") {
          faults.push(`${name} ${line + 1}:${c + 1} \`${lines[line].slice(t.startIndex, t.endIndex)}\` scoped ${s}, not one in the parse tree`);
          break;
        }
      }
    }
  });
}
if (faults.length) {
  console.log(faults.join("\n"));
  console.log(`${faults.length} mismatches in ${checked} tokens`);
  process.exit(1);
}
console.log(`ok: ${checked} tokens`);
