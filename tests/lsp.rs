//! `taskframe lsp` driven over stdio with JSON-RPC, as an editor drives it:
//! initialize, didOpen, didChange, hover, completion, definition,
//! references, rename, codeAction, semanticTokens, documentSymbol, shutdown,
//! exit. Expected positions are computed here from the text (and, for the
//! diagnostics, from `lint --format json`), not copied from the server.

mod support;

use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::Duration;

struct Client {
    child: Child,
    stdin: ChildStdin,
    rx: Receiver<Value>,
    next: i64,
    /// Notifications received while waiting for a response.
    notes: Vec<Value>,
}

impl Client {
    fn start(encodings: &[&str]) -> (Client, Value) {
        let mut c = Client::spawn();
        let caps = c.request(
            "initialize",
            json!({
                "processId": null,
                "rootUri": null,
                "capabilities": { "general": { "positionEncodings": encodings } }
            }),
        );
        c.notify("initialized", json!({}));
        (c, caps)
    }

    /// The server started, not initialized.
    fn spawn() -> Client {
        let mut child = Command::new(assert_cmd::cargo::cargo_bin("taskframe"))
            .arg("lsp")
            .current_dir(support::root())
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap();
        let stdin = child.stdin.take().unwrap();
        let mut out = BufReader::new(child.stdout.take().unwrap());
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            loop {
                let mut len = 0usize;
                loop {
                    let mut line = String::new();
                    if out.read_line(&mut line).unwrap_or(0) == 0 {
                        return;
                    }
                    let line = line.trim_end();
                    if line.is_empty() {
                        break;
                    }
                    if let Some(v) = line.strip_prefix("Content-Length: ") {
                        len = v.parse().unwrap();
                    }
                }
                let mut body = vec![0; len];
                if out.read_exact(&mut body).is_err() {
                    return;
                }
                if tx.send(serde_json::from_slice(&body).unwrap()).is_err() {
                    return;
                }
            }
        });
        Client {
            child,
            stdin,
            rx,
            next: 1,
            notes: Vec::new(),
        }
    }

    /// Bytes as they are, framed or not.
    fn send_bytes(&mut self, b: &[u8]) {
        self.stdin.write_all(b).unwrap();
        self.stdin.flush().unwrap();
    }

    /// The server's peak resident memory so far \[KiB\] (Linux's VmHWM).
    fn peak_kib(&self) -> u64 {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.child.id())).unwrap();
        let line = status.lines().find(|l| l.starts_with("VmHWM:")).unwrap();
        line.split_whitespace().nth(1).unwrap().parse().unwrap()
    }

    /// The next notification of `method` (among those already received first).
    fn note(&mut self, method: &str) -> Value {
        if let Some(i) = self.notes.iter().position(|m| m["method"] == method) {
            return self.notes.remove(i);
        }
        loop {
            let m = self
                .rx
                .recv_timeout(Duration::from_secs(30))
                .unwrap_or_else(|_| panic!("no `{method}`"));
            if m["method"] == method {
                return m;
            }
            self.notes.push(m);
        }
    }

    fn send(&mut self, v: Value) {
        let body = serde_json::to_string(&v).unwrap();
        write!(self.stdin, "Content-Length: {}\r\n\r\n{body}", body.len()).unwrap();
        self.stdin.flush().unwrap();
    }

    fn notify(&mut self, method: &str, params: Value) {
        self.send(json!({ "jsonrpc": "2.0", "method": method, "params": params }));
    }

    fn request(&mut self, method: &str, params: Value) -> Value {
        let m = self.raw(method, params);
        assert!(m.get("error").is_none(), "{method}: {m}");
        m["result"].clone()
    }

    /// The whole response (result or error).
    fn raw(&mut self, method: &str, params: Value) -> Value {
        let id = self.next;
        self.next += 1;
        self.send(json!({ "jsonrpc": "2.0", "id": id, "method": method, "params": params }));
        loop {
            let m = self
                .rx
                .recv_timeout(Duration::from_secs(30))
                .unwrap_or_else(|_| panic!("no answer to `{method}`"));
            if m["id"] == json!(id) {
                return m;
            }
            self.notes.push(m);
        }
    }

    /// The next diagnostics published for `uri`.
    fn diagnostics(&mut self, uri: &str) -> Vec<Value> {
        let is = |m: &Value| {
            m["method"] == "textDocument/publishDiagnostics" && m["params"]["uri"] == uri
        };
        if let Some(i) = self.notes.iter().position(is) {
            let m = self.notes.remove(i);
            return m["params"]["diagnostics"].as_array().unwrap().clone();
        }
        loop {
            let m = self
                .rx
                .recv_timeout(Duration::from_secs(30))
                .expect("diagnostics are published");
            if is(&m) {
                return m["params"]["diagnostics"].as_array().unwrap().clone();
            }
            self.notes.push(m);
        }
    }

    fn open(&mut self, uri: &str, text: &str) -> Vec<Value> {
        self.notify(
            "textDocument/didOpen",
            json!({ "textDocument": { "uri": uri, "languageId": "taskframe", "version": 1, "text": text } }),
        );
        self.diagnostics(uri)
    }

    fn change(&mut self, uri: &str, version: i64, text: &str) -> Vec<Value> {
        self.notify(
            "textDocument/didChange",
            json!({ "textDocument": { "uri": uri, "version": version }, "contentChanges": [{ "text": text }] }),
        );
        self.diagnostics(uri)
    }

    fn at(&mut self, method: &str, uri: &str, pos: Value, extra: Value) -> Value {
        let mut params = json!({ "textDocument": { "uri": uri }, "position": pos });
        if let (Some(p), Some(e)) = (params.as_object_mut(), extra.as_object()) {
            for (k, v) in e {
                p.insert(k.clone(), v.clone());
            }
        }
        self.request(method, params)
    }

    fn stop(mut self) {
        self.request("shutdown", Value::Null);
        self.notify("exit", Value::Null);
        let status = self.child.wait().unwrap();
        assert!(status.success(), "{status}");
    }
}

/// A hover's markdown and the whole result.
fn hover(c: &mut Client, uri: &str, pos: Value) -> (String, Value) {
    let h = c.at("textDocument/hover", uri, pos, json!({}));
    let v = h["contents"]["value"]
        .as_str()
        .unwrap_or_default()
        .to_string();
    (v, h)
}

/// (line, UTF-16 column) of the `n`th occurrence of `needle` (plus `k` characters).
fn pos16(text: &str, needle: &str, n: usize, k: usize) -> Value {
    let at = text.match_indices(needle).nth(n).unwrap().0;
    let at = at
        + text[at..]
            .chars()
            .take(k)
            .map(char::len_utf8)
            .sum::<usize>();
    let line = text[..at].matches('\n').count();
    let start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    json!({ "line": line, "character": text[start..at].encode_utf16().count() })
}

/// The same in UTF-8 bytes.
fn pos8(text: &str, needle: &str, n: usize) -> Value {
    let at = text.match_indices(needle).nth(n).unwrap().0;
    let line = text[..at].matches('\n').count();
    let start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    json!({ "line": line, "character": at - start })
}

/// Apply a list of LSP text edits (UTF-16 positions) to `text`.
fn apply(text: &str, edits: &[Value]) -> String {
    let offset = |p: &Value| {
        let (line, col) = (
            p["line"].as_u64().unwrap() as usize,
            p["character"].as_u64().unwrap() as usize,
        );
        let start: usize = text.split_inclusive('\n').take(line).map(str::len).sum();
        let mut units = 0;
        let mut at = start;
        for c in text[start..].chars() {
            if units >= col || c == '\n' {
                break;
            }
            units += c.len_utf16();
            at += c.len_utf8();
        }
        at
    };
    let mut spans: Vec<(usize, usize, String)> = edits
        .iter()
        .map(|e| {
            (
                offset(&e["range"]["start"]),
                offset(&e["range"]["end"]),
                e["newText"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    spans.sort_by_key(|s| std::cmp::Reverse(s.0));
    let mut out = text.to_string();
    for (a, b, t) in spans {
        out.replace_range(a..b, &t);
    }
    out
}

fn lint_codes(text: &str) -> Vec<String> {
    lint_codes_at(std::path::Path::new("t.task"), text)
}

/// The tutorial's task with a non-ASCII line (a `µm` unit and a `Ø` in a
/// comment before further tokens), to check UTF-16 positions.
fn press() -> String {
    std::fs::read_to_string(support::root().join("README.md"))
        .map(|r| {
            let start = r.rfind("<!-- file: press.task -->").unwrap();
            let body = &r[start..];
            let a = body.find("```text\n").unwrap() + 8;
            let b = a + body[a..].find("```").unwrap();
            body[a..b].to_string()
        })
        .unwrap()
        .replace(
            "point [0, 0, 0] mm; normal [0, 0, 1]",
            "point [0, 0, 2] µm; normal [0, 0, 1]  # Ø 40 mm pad",
        )
}

#[test]
fn the_server_answers_an_editor_over_stdio() {
    let (mut c, init) = Client::start(&["utf-16"]);
    let caps = &init["capabilities"];
    assert_eq!(caps["positionEncoding"], "utf-16");
    for k in [
        "hoverProvider",
        "completionProvider",
        "definitionProvider",
        "referencesProvider",
        "renameProvider",
        "documentSymbolProvider",
        "codeActionProvider",
        "semanticTokensProvider",
    ] {
        assert!(!caps[k].is_null(), "{k}");
    }

    // diagnostics as lint gives them (lint's JSON is 1-based, characters;
    // ASCII lines: UTF-16 columns are characters)
    let rel = "tests/fixtures/lint/tf0201_natural_and_commanded.task";
    let text = std::fs::read_to_string(support::root().join(rel)).unwrap();
    let uri = "file:///fixture/tf0201.task";
    let ds = c.open(uri, &text);
    let lint = support::json(&support::cli(&["lint", "--format", "json", rel], 1).stdout);
    assert_eq!(ds.len(), lint.as_array().unwrap().len());
    let (d, l) = (&ds[0], &lint[0]);
    assert_eq!(d["code"], l["code"]);
    assert_eq!(d["severity"], 1);
    assert_eq!(d["source"], "taskframe");
    assert_eq!(d["range"]["start"]["line"], l["line"].as_u64().unwrap() - 1);
    assert_eq!(
        d["range"]["start"]["character"],
        l["column"].as_u64().unwrap() - 1
    );
    assert_eq!(
        d["range"]["end"]["character"],
        l["end_column"].as_u64().unwrap() - 1
    );
    assert!(
        d["message"]
            .as_str()
            .unwrap()
            .contains(l["message"].as_str().unwrap())
    );
    assert!(d["message"].as_str().unwrap().contains("help: "));
    let related = d["relatedInformation"].as_array().unwrap();
    assert!(
        related
            .iter()
            .any(|r| r["message"] == "natural constraint here: `vz = 0`"
                && r["location"]["range"]["start"]["line"]
                    == l["labels"][1]["line"].as_u64().unwrap() - 1)
    );

    // the quick fix removes the motion the contact fixes; the file is then clean of TF0201
    let actions = c.request(
        "textDocument/codeAction",
        json!({ "textDocument": { "uri": uri }, "range": d["range"], "context": { "diagnostics": [d] } }),
    );
    let a = &actions[0];
    assert_eq!(a["kind"], "quickfix");
    let edits = a["edit"]["changes"][uri].as_array().unwrap();
    let fixed = apply(&text, edits);
    assert!(
        !lint_codes(&fixed).contains(&"TF0201".to_string()),
        "{fixed}"
    );
    // didChange with the fix: after the debounce, TF0201 is gone
    let ds = c.change(uri, 2, &fixed);
    assert!(ds.iter().all(|d| d["code"] != "TF0201"), "{ds:?}");

    // a did-you-mean quick fix
    let rel = "tests/fixtures/lint/tf0704_unknown_property.task";
    let text = std::fs::read_to_string(support::root().join(rel)).unwrap();
    let uri2 = "file:///fixture/tf0704.task";
    let ds = c.open(uri2, &text);
    let d = ds.iter().find(|d| d["code"] == "TF0704").expect("TF0704");
    let actions = c.request(
        "textDocument/codeAction",
        json!({ "textDocument": { "uri": uri2 }, "range": d["range"], "context": { "diagnostics": [d] } }),
    );
    let edits = actions[0]["edit"]["changes"][uri2].as_array().unwrap();
    let fixed = apply(&text, edits);
    assert!(
        !lint_codes(&fixed).contains(&"TF0704".to_string()),
        "{fixed}"
    );

    // the tutorial's task, with a non-ASCII line
    let text = press();
    let uri = "file:///press.task";
    let ds = c.open(uri, &text);
    assert!(ds.is_empty(), "{ds:?}");

    // hover: a quantity in SI and as written; an axis variable's mode; a phase's σ
    let (v, _) = hover(&mut c, uri, pos16(&text, "1e4 N/m", 0, 1));
    assert!(
        v.contains("`1e4 N/m` = 10000") && v.contains("stiffness"),
        "{v}"
    );
    let (v, h) = hover(&mut c, uri, pos16(&text, "µm", 0, 1));
    assert!(
        v.contains("`[0, 0, 2] µm` = [0, 0, 2.000e-6] m (length)"),
        "{v}"
    );
    // UTF-16: the hover's range starts where `[0, 0, 0] µm` starts, counted in code units
    assert_eq!(h["range"]["start"], pos16(&text, "[0, 0, 2] µm", 0, 0));
    let (v, _) = hover(&mut c, uri, pos16(&text, "vz = 0", 0, 0));
    assert!(
        v.contains("force-controlled (σ = 0)") && v.contains("phase `press`"),
        "{v}"
    );
    let (v, _) = hover(&mut c, uri, pos16(&text, "phase press", 0, 7));
    assert!(
        v.contains("σ = [1, 1, 0, 1, 1, 1]") && v.contains("bias wrench"),
        "{v}"
    );

    // completion: a part's properties with units; features after `board.`; phases after `->`
    let items = c.at(
        "textDocument/completion",
        uri,
        pos16(&text, "stiffness 1e4", 0, 0),
        json!({}),
    );
    let stiff = items
        .as_array()
        .unwrap()
        .iter()
        .find(|i| i["label"] == "stiffness")
        .expect("stiffness");
    assert!(stiff["detail"].as_str().unwrap().contains("[N/m]"));
    let items = c.at(
        "textDocument/completion",
        uri,
        pos16(&text, "board.normal", 0, 6),
        json!({}),
    );
    assert!(
        items
            .as_array()
            .unwrap()
            .iter()
            .any(|i| i["label"] == "normal")
    );
    let items = c.at(
        "textDocument/completion",
        uri,
        pos16(&text, "-> press", 0, 3),
        json!({}),
    );
    let labels: Vec<&str> = items
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["label"].as_str().unwrap())
        .collect();
    assert!(labels.contains(&"press") && labels.contains(&"approach") && labels.contains(&"done"));
    let items = c.at(
        "textDocument/completion",
        uri,
        pos16(&text, "force_bandwidth", 0, 0),
        json!({}),
    );
    assert!(
        items
            .as_array()
            .unwrap()
            .iter()
            .any(|i| i["label"] == "force_bandwidth")
    );

    // definition and references
    let def = c.at(
        "textDocument/definition",
        uri,
        pos16(&text, "-> press", 0, 3),
        json!({}),
    );
    assert_eq!(def["range"]["start"], pos16(&text, "phase press", 0, 6));
    let refs = c.at(
        "textDocument/references",
        uri,
        pos16(&text, "board: plane", 0, 0),
        json!({ "context": { "includeDeclaration": true } }),
    );
    // the declaration and `z along board.normal` (not the comment's "board")
    let starts: Vec<&Value> = refs
        .as_array()
        .unwrap()
        .iter()
        .map(|r| &r["range"]["start"])
        .collect();
    assert_eq!(
        starts,
        [
            &pos16(&text, "board: plane", 0, 0),
            &pos16(&text, "board.normal", 0, 0)
        ],
        "{refs}"
    );

    // rename a phase: every use follows, and the task still lints clean
    let edit = c.at(
        "textDocument/rename",
        uri,
        pos16(&text, "phase press", 0, 6),
        json!({ "newName": "squeeze" }),
    );
    let renamed = apply(&text, edit["changes"][uri].as_array().unwrap());
    assert!(
        !renamed.contains("phase press")
            && renamed.contains("task press {")
            && renamed.contains("-> squeeze")
            && renamed.contains("during squeeze")
    );
    assert!(lint_codes(&renamed).is_empty(), "{renamed}");

    // a name already taken, or not a name, is refused
    for bad in ["approach", "2fast"] {
        let m = c.raw(
            "textDocument/rename",
            json!({ "textDocument": { "uri": uri }, "position": pos16(&text, "phase press", 0, 6), "newName": bad }),
        );
        assert_eq!(m["error"]["code"], -32602, "{m}");
    }

    // the outline
    let syms = c.request(
        "textDocument/documentSymbol",
        json!({ "textDocument": { "uri": uri } }),
    );
    let kids: Vec<&str> = syms[0]["children"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(syms[0]["name"], "press");
    assert!(
        kids.contains(&"approach") && kids.contains(&"press") && kids.contains(&"f"),
        "{kids:?}"
    );

    // semantic tokens, decoded: `normal` after `µm` is at its UTF-16 column
    let toks = c.request(
        "textDocument/semanticTokens/full",
        json!({ "textDocument": { "uri": uri } }),
    );
    let legend = caps["semanticTokensProvider"]["legend"]["tokenTypes"].clone();
    let data: Vec<u64> = toks["data"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    let (mut line, mut col) = (0, 0);
    let mut decoded = Vec::new();
    for t in data.chunks(5) {
        if t[0] > 0 {
            line += t[0];
            col = t[1];
        } else {
            col += t[1];
        }
        decoded.push((
            line,
            col,
            t[2],
            legend[t[3] as usize].as_str().unwrap().to_string(),
        ));
    }
    let normal = pos16(&text, "normal [0, 0, 1]  #", 0, 0);
    assert!(
        decoded.contains(&(
            normal["line"].as_u64().unwrap(),
            normal["character"].as_u64().unwrap(),
            6,
            "property".into()
        )),
        "{decoded:?}"
    );
    let unit = pos16(&text, "µm", 0, 0);
    assert!(decoded.contains(&(
        unit["line"].as_u64().unwrap(),
        unit["character"].as_u64().unwrap(),
        2,
        "type".into()
    )));
    let comment = pos16(&text, "# Ø 40 mm pad", 0, 0);
    assert!(decoded.contains(&(
        comment["line"].as_u64().unwrap(),
        comment["character"].as_u64().unwrap(),
        "# Ø 40 mm pad".encode_utf16().count() as u64,
        "comment".into()
    )));
    assert!(
        decoded.contains(&(1, 0, 4, "keyword".into())),
        "`task` on line 2: {:?}",
        &decoded[..3]
    );
    c.stop();
}

#[test]
fn utf8_positions_when_the_client_offers_them() {
    let (mut c, init) = Client::start(&["utf-8", "utf-16"]);
    assert_eq!(init["capabilities"]["positionEncoding"], "utf-8");
    let text = press();
    let uri = "file:///press.task";
    assert!(c.open(uri, &text).is_empty());
    // hover on `normal` (a byte column past `µm`) names the property's line,
    // and the definition of `board` from `board.normal` lands on its byte column
    let def = c.at(
        "textDocument/definition",
        uri,
        pos8(&text, "board.normal", 0),
        json!({}),
    );
    assert_eq!(def["range"]["start"], pos8(&text, "board: plane", 0));
    let h = c.at("textDocument/hover", uri, pos8(&text, "µm", 0), json!({}));
    assert_eq!(h["range"]["start"], pos8(&text, "[0, 0, 2] µm", 0));
    // every byte column of the non-ASCII line (inside `µ`, `Ø`, past the
    // end): an answer, never an error or a dead server
    let line = pos8(&text, "µm", 0)["line"].clone();
    let len = text
        .lines()
        .nth(line.as_u64().unwrap() as usize)
        .unwrap()
        .len();
    for col in 0..len + 3 {
        let pos = json!({ "line": line, "character": col });
        for method in [
            "textDocument/hover",
            "textDocument/completion",
            "textDocument/definition",
        ] {
            let m = c.raw(
                method,
                json!({ "textDocument": { "uri": uri }, "position": pos }),
            );
            assert!(m.get("error").is_none(), "{method} at {col}: {m}");
        }
    }
    c.stop();
}

#[test]
fn a_half_typed_file_still_completes_and_highlights() {
    let (mut c, _) = Client::start(&[]);
    let text = press();
    let uri = "file:///press.task";
    c.open(uri, &text);
    // a syntax error mid-edit: the diagnostic is TF0001, and the names of
    // the last text that parsed still complete
    let broken = text.replace("until t > 1 s -> done", "until t > 1 s -> ");
    let ds = c.change(uri, 2, &broken);
    assert!(ds.iter().any(|d| d["code"] == "TF0001"), "{ds:?}");
    let items = c.at(
        "textDocument/completion",
        uri,
        pos16(&broken, "-> \n", 0, 3),
        json!({}),
    );
    assert!(
        items
            .as_array()
            .unwrap()
            .iter()
            .any(|i| i["label"] == "approach")
    );
    let toks = c.request(
        "textDocument/semanticTokens/full",
        json!({ "textDocument": { "uri": uri } }),
    );
    assert!(toks["data"].as_array().unwrap().len() > 100);
    c.stop();
}

/// The server is up and answering: a request to an open document answered.
fn answers(c: &mut Client, uri: &str) {
    let r = c.raw(
        "textDocument/documentSymbol",
        json!({ "textDocument": { "uri": uri } }),
    );
    assert!(r["result"].is_array(), "{r}");
}

#[test]
fn hostile_messages_are_answered_or_logged_and_the_server_stays_up() {
    let (mut c, _) = Client::start(&[]);
    let uri = "file:///tmp/hostile.task";
    c.open(uri, &press());
    let frame = |body: &str| format!("Content-Length: {}\r\n\r\n{body}", body.len());
    // each hostile message, then a valid request that must be answered
    let hostile: Vec<(String, &str)> = vec![
        (
            frame(
                r#"{"jsonrpc":"2.0","method":"textDocument/didOpen","params":{"textDocument":{"uri":"file:///x.task"}}}"#,
            ),
            "log",
        ),
        (
            frame(r#"{"jsonrpc":"2.0","method":"textDocument/didChange","params":7}"#),
            "log",
        ),
        (
            frame(r#"{"jsonrpc":"2.0","method":"textDocument/didClose","params":null}"#),
            "log",
        ),
        (frame("this is not json"), "log"),
        (frame("[1,2,3]"), "log"),
        (
            frame(r#"{"jsonrpc":"2.0","id":900,"method":17}"#),
            "error 900",
        ),
        (
            frame(
                r#"{"jsonrpc":"2.0","id":901,"method":"textDocument/hover","params":{"textDocument":3}}"#,
            ),
            "error 901",
        ),
        (
            "Content-Length: 18446744073709551615\r\n\r\n".to_string(),
            "log",
        ),
        (
            "Content-Length: 1000000000\r\n\r\n{\"jsonrpc\":".to_string(),
            "log",
        ),
        ("Content-Length: banana\r\n\r\n".to_string(), "log"),
        ("what is this\r\n\r\n".to_string(), "log"),
        (frame(&"[".repeat(200_000)), "log"),
    ];
    for (m, expect) in &hostile {
        c.send_bytes(m.as_bytes());
        match expect.strip_prefix("error ") {
            Some(id) => {
                let id: i64 = id.parse().unwrap();
                let r = loop {
                    let m =
                        c.rx.recv_timeout(Duration::from_secs(30))
                            .expect("an answer");
                    if m["id"] == json!(id) {
                        break m;
                    }
                };
                assert!(r["error"]["code"].as_i64().is_some(), "{r}");
            }
            None => {
                let log = c.note("window/logMessage");
                assert!(
                    log["params"]["message"]
                        .as_str()
                        .unwrap()
                        .contains("ignored"),
                    "{log}"
                );
            }
        }
        answers(&mut c, uri);
    }
    // a claimed gigabyte is refused before it is allocated
    let peak = c.peak_kib();
    assert!(peak < 200 * 1024, "peak resident memory {peak} KiB");
    c.stop();
}

#[test]
fn initialize_with_bad_params_is_an_error_and_the_next_one_is_answered() {
    let mut c = Client::spawn();
    let r = c.raw("textDocument/hover", json!({}));
    assert_eq!(r["error"]["code"], json!(-32002), "{r}");
    let r = c.raw("initialize", json!({ "capabilities": 5 }));
    assert_eq!(r["error"]["code"], json!(-32602), "{r}");
    let r = c.raw(
        "initialize",
        json!({ "processId": null, "rootUri": null, "capabilities": {} }),
    );
    assert!(r["result"]["capabilities"].is_object(), "{r}");
    c.notify("initialized", json!({}));
    c.stop();
}

#[test]
fn shutdown_is_answered_whatever_follows_and_exit_ends_the_server() {
    let (mut c, _) = Client::start(&[]);
    let r = c.raw("shutdown", Value::Null);
    assert!(r.get("error").is_none() && r["result"].is_null(), "{r}");
    // anything but `exit` after it: refused, not fatal
    let r = c.raw("textDocument/hover", json!({}));
    assert_eq!(r["error"]["code"], json!(-32600), "{r}");
    c.notify("textDocument/didOpen", json!({}));
    c.send_bytes(b"Content-Length: 3\r\n\r\nxyz");
    c.notify("exit", Value::Null);
    let status = c.child.wait().unwrap();
    assert!(status.success(), "{status}");
}

#[test]
fn a_document_s_files_resolve_against_its_path_not_its_uri() {
    // the shipped tasks and robots, in a folder whose name needs escaping
    let tmp = tempfile::tempdir().unwrap();
    let base = tmp.path().join("my cell µ");
    for d in ["tasks", "robots"] {
        std::fs::create_dir_all(base.join(d)).unwrap();
    }
    let task = std::fs::read_to_string(support::root().join("tasks/ur5e_peg.task")).unwrap();
    std::fs::write(base.join("tasks/ur5e_peg.task"), &task).unwrap();
    std::fs::copy(
        support::root().join("robots/ur5e.urdf"),
        base.join("robots/ur5e.urdf"),
    )
    .unwrap();
    let escaped: String = base
        .join("tasks/ur5e_peg.task")
        .display()
        .to_string()
        .bytes()
        .map(|b| match b {
            b'/' | b'-' | b'_' | b'.' => (b as char).to_string(),
            b if b.is_ascii_alphanumeric() => (b as char).to_string(),
            b => format!("%{b:02X}"),
        })
        .collect();
    let uri = format!("file://{escaped}");
    let want = lint_codes_at(&base.join("tasks/ur5e_peg.task"), &task);
    let (mut c, _) = Client::start(&[]);
    let got: Vec<String> = c
        .open(&uri, &task)
        .iter()
        .map(|d| d["code"].as_str().unwrap().to_string())
        .collect();
    assert!(!got.contains(&"TF0302".to_string()), "{got:?}");
    assert_eq!(got, want);
    // unsaved, it resolves against the workspace root
    c.stop();
    let mut c = Client::spawn();
    let root = format!("file://{}", escaped.trim_end_matches("/ur5e_peg.task"));
    c.request(
        "initialize",
        json!({ "processId": null, "rootUri": root, "capabilities": {} }),
    );
    let got: Vec<String> = c
        .open("untitled:Untitled-1", &task)
        .iter()
        .map(|d| d["code"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(got, want);
    c.stop();
}

fn lint_codes_at(path: &std::path::Path, text: &str) -> Vec<String> {
    let f = taskframe::source::SourceFile::new(path.display().to_string(), text);
    taskframe::driver::lint(&f)
        .diagnostics
        .iter()
        .map(|d| d.code.0.to_string())
        .collect()
}

#[test]
fn a_robot_file_that_is_a_fifo_or_a_device_is_a_diagnostic_not_a_frozen_server() {
    let tmp = tempfile::tempdir().unwrap();
    let fifo = tmp.path().join("arm.urdf");
    assert!(
        std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let template =
        std::fs::read_to_string(support::root().join("tests/fixtures/urdf/arm.task")).unwrap();
    let (mut c, _) = Client::start(&[]);
    for (robot, says) in [
        (fifo.display().to_string(), "is a FIFO, not a regular file"),
        ("/dev/zero".to_string(), "is a character device"),
        ("/dev/stdin".to_string(), "not a regular file"),
    ] {
        let uri = format!("file://{}/t.task", tmp.path().display());
        let ds = c.open(&uri, &template.replace("robot.urdf", &robot));
        assert!(
            ds.iter()
                .any(|d| d["message"].as_str().unwrap().contains(says)),
            "{robot}: {ds:?}"
        );
        answers(&mut c, &uri);
    }
    c.stop();
}

#[test]
fn a_document_with_cr_line_ends_has_its_lines() {
    let lf = std::fs::read_to_string(
        support::root().join("tests/fixtures/lint/many_errors_in_one_pass.task"),
    )
    .unwrap();
    let text = lf.replace('\n', "\r");
    let (mut c, _) = Client::start(&[]);
    let uri = "file:///tmp/cr.task";
    let ds = c.open(uri, &text);
    let want: Vec<(String, u64)> = lint_json(&lf);
    let got: Vec<(String, u64)> = ds
        .iter()
        .map(|d| {
            (
                d["code"].as_str().unwrap().to_string(),
                d["range"]["start"]["line"].as_u64().unwrap(),
            )
        })
        .collect();
    assert!(
        want.len() >= 3 && want.iter().any(|(_, l)| *l > 3),
        "{want:?}"
    );
    assert_eq!(got, want);
    c.stop();
}

/// (code, 0-based line) of each diagnostic `lint` gives for `text`.
fn lint_json(text: &str) -> Vec<(String, u64)> {
    let f = taskframe::source::SourceFile::new("t.task", text);
    taskframe::driver::lint(&f)
        .diagnostics
        .iter()
        .map(|d| {
            (
                d.code.0.to_string(),
                f.line_col(d.span.start).line as u64 - 1,
            )
        })
        .collect()
}
