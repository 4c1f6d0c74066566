//! `taskframe lsp`: a language server over stdio (rust-analyzer's
//! `lsp-server` scaffold and `lsp-types`), reusing the parser, the analysis
//! and the compiler: the diagnostics `lint` gives, where the user types.
//!
//! - **Diagnostics** on open (at once) and on change (after [`DEBOUNCE`]
//!   without a further change): lint's, with their rule code, severity,
//!   secondary labels as related information and the help in the message.
//! - **Hover**: a quantity in SI and as written, a unit's dimension, an axis
//!   variable's mode in its phase (from the compiled artifact), a phase's σ
//!   and bias wrench, a name's declaration, a diagnostic's rule.
//! - **Completion**: block keywords and the properties of the block the
//!   cursor is in (with units), features after `PART.`, signals in
//!   conditions, phase names after `->`.
//! - **Definition, references, rename** of tasks, frames, phases,
//!   environments, tools and named values ([`index`]); the **outline**.
//! - **Quick fixes**: a did-you-mean replaced, a motion commanded where the
//!   contact fixes it removed.
//! - **Semantic tokens** from the parse tree ([`crate::syntax::tokens`]).
//! - **Positions** in UTF-16 code units, or UTF-8 bytes when the client
//!   offers them ([`pos`]).
//!
//! lsp-server and lsp-types do not leave this module.

mod features;
mod index;
mod pos;

use crate::diagnostic::{Diagnostic, Severity};
use crate::model::artifact::CompiledTask;
use crate::model::task::CheckedTask;
use crate::source::SourceFile;
use crate::syntax::ast::Ast;
use lsp_server::{Connection, ErrorCode, Message, Notification, Request, Response};
use lsp_types as lt;
use std::collections::HashMap;
use std::time::{Duration, Instant};

/// How long a document must go unchanged before it is analysed again.
pub const DEBOUNCE: Duration = Duration::from_millis(40);

/// Why the server stopped before an orderly shutdown.
#[derive(Debug)]
pub struct LspError(pub String);

impl std::fmt::Display for LspError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "language server: {}", self.0)
    }
}

impl std::error::Error for LspError {}

impl crate::model::outcome::ExitStatus for LspError {
    fn exit_code(&self) -> u8 {
        1
    }
}

fn err(e: impl std::fmt::Display) -> LspError {
    LspError(e.to_string())
}

/// Serve on stdin/stdout until the client shuts the server down.
pub fn run_stdio() -> Result<(), LspError> {
    let (conn, io) = Connection::stdio();
    serve(&conn)?;
    drop(conn);
    io.join().map_err(err)
}

/// One open document and what its last analysis found.
pub(crate) struct Doc {
    pub(crate) uri: lt::Uri,
    pub(crate) file: SourceFile,
    pub(crate) lines: pos::Lines,
    pub(crate) diagnostics: Vec<Diagnostic>,
    pub(crate) tasks: Vec<CheckedTask>,
    /// The AST and its names; from the last text that parsed, so that
    /// completion and navigation work on a half-typed line.
    pub(crate) ast: Ast,
    pub(crate) index: index::Index,
    /// Compiled on demand (hover), per task.
    compiled: Vec<Option<CompiledTask>>,
}

impl Doc {
    fn new(uri: lt::Uri, text: String, utf8: bool, previous: Option<Doc>) -> Doc {
        let file = SourceFile::new(uri.as_str().to_string(), text);
        let lines = pos::Lines::new(&file.text, utf8);
        let (ast, parse_errors) = crate::syntax::parse(&file);
        let parsed = parse_errors.is_empty();
        let a = crate::driver::lint_parsed(&file, &ast, parse_errors);
        let (ast, index) = match previous {
            Some(p) if !parsed => (p.ast, p.index),
            _ => {
                let ix = index::Index::of(&ast);
                (ast, ix)
            }
        };
        let compiled = vec![None; a.tasks.len()];
        Doc {
            uri,
            file,
            lines,
            diagnostics: a.diagnostics,
            tasks: a.tasks,
            ast,
            index,
            compiled,
        }
    }

    pub(crate) fn text(&self) -> &str {
        &self.file.text
    }

    /// The compiled artifact of the task named `name`, compiled once.
    pub(crate) fn compiled(&mut self, name: &str) -> Option<&CompiledTask> {
        let i = self.tasks.iter().position(|t| t.name == name)?;
        if self.compiled[i].is_none() {
            let (c, _) = crate::driver::compile(&self.tasks[i], &self.file);
            self.compiled[i] = Some(c);
        }
        self.compiled[i].as_ref()
    }
}

struct Server<'a> {
    conn: &'a Connection,
    utf8: bool,
    docs: HashMap<String, Doc>,
    /// Text received but not analysed yet, and when to analyse it.
    pending: HashMap<String, (lt::Uri, String, Instant)>,
}

fn capabilities(utf8: bool) -> lt::ServerCapabilities {
    lt::ServerCapabilities {
        position_encoding: Some(if utf8 {
            lt::PositionEncodingKind::UTF8
        } else {
            lt::PositionEncodingKind::UTF16
        }),
        text_document_sync: Some(lt::TextDocumentSyncCapability::Kind(
            lt::TextDocumentSyncKind::FULL,
        )),
        hover_provider: Some(lt::HoverProviderCapability::Simple(true)),
        completion_provider: Some(lt::CompletionOptions {
            trigger_characters: Some(vec![".".into(), ">".into(), " ".into()]),
            ..Default::default()
        }),
        definition_provider: Some(lt::OneOf::Left(true)),
        references_provider: Some(lt::OneOf::Left(true)),
        rename_provider: Some(lt::OneOf::Right(lt::RenameOptions {
            prepare_provider: Some(true),
            work_done_progress_options: Default::default(),
        })),
        document_symbol_provider: Some(lt::OneOf::Left(true)),
        code_action_provider: Some(lt::CodeActionProviderCapability::Options(
            lt::CodeActionOptions {
                code_action_kinds: Some(vec![lt::CodeActionKind::QUICKFIX]),
                ..Default::default()
            },
        )),
        semantic_tokens_provider: Some(
            lt::SemanticTokensServerCapabilities::SemanticTokensOptions(
                lt::SemanticTokensOptions {
                    legend: features::legend(),
                    full: Some(lt::SemanticTokensFullOptions::Bool(true)),
                    range: None,
                    work_done_progress_options: Default::default(),
                },
            ),
        ),
        ..Default::default()
    }
}

/// The server's loop on a connection: initialize, then requests and
/// notifications until `shutdown` and `exit`.
pub fn serve(conn: &Connection) -> Result<(), LspError> {
    let (id, params) = conn.initialize_start().map_err(err)?;
    let init: lt::InitializeParams = serde_json::from_value(params).map_err(err)?;
    let utf8 = init
        .capabilities
        .general
        .as_ref()
        .and_then(|g| g.position_encodings.as_ref())
        .is_some_and(|e| e.contains(&lt::PositionEncodingKind::UTF8));
    let result = lt::InitializeResult {
        capabilities: capabilities(utf8),
        server_info: Some(lt::ServerInfo {
            name: "taskframe".into(),
            version: Some(env!("CARGO_PKG_VERSION").into()),
        }),
    };
    conn.initialize_finish(id, serde_json::to_value(result).map_err(err)?)
        .map_err(err)?;
    let mut s = Server {
        conn,
        utf8,
        docs: HashMap::new(),
        pending: HashMap::new(),
    };
    loop {
        let due = s.pending.values().map(|p| p.2).min();
        let msg = match due {
            Some(at) => {
                match conn
                    .receiver
                    .recv_timeout(at.saturating_duration_since(Instant::now()))
                {
                    Ok(m) => Some(m),
                    Err(crossbeam_timeout) if crossbeam_timeout.is_timeout() => None,
                    Err(_) => return Ok(()),
                }
            }
            None => match conn.receiver.recv() {
                Ok(m) => Some(m),
                Err(_) => return Ok(()),
            },
        };
        match msg {
            None => s.analyse_due(false)?,
            Some(Message::Request(req)) => {
                if conn.handle_shutdown(&req).map_err(err)? {
                    return Ok(());
                }
                s.request(req)?;
            }
            Some(Message::Notification(n)) => s.notification(n)?,
            Some(Message::Response(_)) => {}
        }
    }
}

impl Server<'_> {
    fn send(&self, m: Message) -> Result<(), LspError> {
        self.conn.sender.send(m).map_err(err)
    }

    /// Analyse the pending documents whose time has come (or all of them,
    /// before a request reads one) and publish their diagnostics.
    fn analyse_due(&mut self, all: bool) -> Result<(), LspError> {
        let now = Instant::now();
        let due: Vec<String> = self
            .pending
            .iter()
            .filter(|(_, p)| all || p.2 <= now)
            .map(|(k, _)| k.clone())
            .collect();
        for key in due {
            if let Some((uri, text, _)) = self.pending.remove(&key) {
                let previous = self.docs.remove(&key);
                let doc = Doc::new(uri, text, self.utf8, previous);
                self.publish(&doc)?;
                self.docs.insert(key, doc);
            }
        }
        Ok(())
    }

    fn publish(&self, doc: &Doc) -> Result<(), LspError> {
        let params = lt::PublishDiagnosticsParams {
            uri: doc.uri.clone(),
            diagnostics: doc
                .diagnostics
                .iter()
                .map(|d| features::diagnostic(doc, d))
                .collect(),
            version: None,
        };
        self.send(Message::Notification(Notification::new(
            "textDocument/publishDiagnostics".into(),
            params,
        )))
    }

    fn notification(&mut self, n: Notification) -> Result<(), LspError> {
        match n.method.as_str() {
            "textDocument/didOpen" => {
                let p: lt::DidOpenTextDocumentParams =
                    serde_json::from_value(n.params).map_err(err)?;
                let key = p.text_document.uri.as_str().to_string();
                self.pending.remove(&key);
                let doc = Doc::new(p.text_document.uri, p.text_document.text, self.utf8, None);
                self.publish(&doc)?;
                self.docs.insert(key, doc);
            }
            "textDocument/didChange" => {
                let p: lt::DidChangeTextDocumentParams =
                    serde_json::from_value(n.params).map_err(err)?;
                // full sync: the last change is the whole text
                if let Some(c) = p.content_changes.into_iter().last() {
                    let key = p.text_document.uri.as_str().to_string();
                    self.pending.insert(
                        key,
                        (p.text_document.uri, c.text, Instant::now() + DEBOUNCE),
                    );
                }
            }
            "textDocument/didClose" => {
                let p: lt::DidCloseTextDocumentParams =
                    serde_json::from_value(n.params).map_err(err)?;
                let key = p.text_document.uri.as_str().to_string();
                self.pending.remove(&key);
                self.docs.remove(&key);
                self.send(Message::Notification(Notification::new(
                    "textDocument/publishDiagnostics".into(),
                    lt::PublishDiagnosticsParams {
                        uri: p.text_document.uri,
                        diagnostics: Vec::new(),
                        version: None,
                    },
                )))?;
            }
            _ => {}
        }
        Ok(())
    }

    fn request(&mut self, req: Request) -> Result<(), LspError> {
        // a request reads the text the editor shows: analyse it first
        self.analyse_due(true)?;
        let id = req.id.clone();
        let method = req.method.clone();
        // a defect in one answer is that request's error, not the editor's lost server
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.dispatch(req)))
            .unwrap_or_else(|_| {
                Err((
                    ErrorCode::InternalError,
                    format!("taskframe's language server failed on `{method}` (a defect: please report it)"),
                ))
            });
        let response = match result {
            Ok(v) => Response::new_ok(id, v),
            Err((code, message)) => Response::new_err(id, code as i32, message),
        };
        self.send(Message::Response(response))
    }

    fn doc(&mut self, uri: &lt::Uri) -> Result<&mut Doc, (ErrorCode, String)> {
        self.docs.get_mut(uri.as_str()).ok_or((
            ErrorCode::InvalidParams,
            format!("{} is not open", uri.as_str()),
        ))
    }

    fn dispatch(&mut self, req: Request) -> Result<serde_json::Value, (ErrorCode, String)> {
        fn params<P: serde::de::DeserializeOwned>(
            v: serde_json::Value,
        ) -> Result<P, (ErrorCode, String)> {
            serde_json::from_value(v).map_err(|e| (ErrorCode::InvalidParams, e.to_string()))
        }
        fn json(v: impl serde::Serialize) -> Result<serde_json::Value, (ErrorCode, String)> {
            serde_json::to_value(v).map_err(|e| (ErrorCode::InternalError, e.to_string()))
        }
        let Request {
            method, params: p, ..
        } = req;
        match method.as_str() {
            "textDocument/hover" => {
                let p: lt::HoverParams = params(p)?;
                let tp = p.text_document_position_params;
                let doc = self.doc(&tp.text_document.uri)?;
                json(features::hover(doc, tp.position))
            }
            "textDocument/completion" => {
                let p: lt::CompletionParams = params(p)?;
                let tp = p.text_document_position;
                let doc = self.doc(&tp.text_document.uri)?;
                json(features::complete(doc, tp.position))
            }
            "textDocument/definition" => {
                let p: lt::GotoDefinitionParams = params(p)?;
                let tp = p.text_document_position_params;
                let doc = self.doc(&tp.text_document.uri)?;
                json(features::definition(doc, tp.position))
            }
            "textDocument/references" => {
                let p: lt::ReferenceParams = params(p)?;
                let tp = p.text_document_position;
                let doc = self.doc(&tp.text_document.uri)?;
                json(features::references(
                    doc,
                    tp.position,
                    p.context.include_declaration,
                ))
            }
            "textDocument/prepareRename" => {
                let p: lt::TextDocumentPositionParams = params(p)?;
                let doc = self.doc(&p.text_document.uri)?;
                json(features::prepare_rename(doc, p.position))
            }
            "textDocument/rename" => {
                let p: lt::RenameParams = params(p)?;
                let tp = p.text_document_position;
                let doc = self.doc(&tp.text_document.uri)?;
                json(features::rename(doc, tp.position, &p.new_name)?)
            }
            "textDocument/documentSymbol" => {
                let p: lt::DocumentSymbolParams = params(p)?;
                let doc = self.doc(&p.text_document.uri)?;
                json(features::symbols(doc))
            }
            "textDocument/codeAction" => {
                let p: lt::CodeActionParams = params(p)?;
                let doc = self.doc(&p.text_document.uri)?;
                json(features::code_actions(doc, p.range))
            }
            "textDocument/semanticTokens/full" => {
                let p: lt::SemanticTokensParams = params(p)?;
                let doc = self.doc(&p.text_document.uri)?;
                json(features::semantic_tokens(doc))
            }
            other => Err((
                ErrorCode::MethodNotFound,
                format!("taskframe's language server does not answer `{other}`"),
            )),
        }
    }
}

/// An LSP severity for a diagnostic's.
fn severity(s: Severity) -> lt::DiagnosticSeverity {
    match s {
        Severity::Error => lt::DiagnosticSeverity::ERROR,
        Severity::Warning => lt::DiagnosticSeverity::WARNING,
    }
}

/// A server on an in-memory connection, for the benchmark: the time from
/// a `didChange` to its `publishDiagnostics`, as an editor sees it.
#[doc(hidden)]
pub struct BenchSession {
    client: Connection,
    server: Option<std::thread::JoinHandle<Result<(), LspError>>>,
    version: i32,
    uri: lt::Uri,
}

impl BenchSession {
    pub fn new(text: &str) -> BenchSession {
        let (server, client) = Connection::memory();
        let handle = std::thread::spawn(move || serve(&server));
        let init = serde_json::json!({ "processId": null, "rootUri": null, "capabilities": {} });
        let req = Request::new(1.into(), "initialize".into(), init);
        client
            .sender
            .send(Message::Request(req))
            .expect("the server runs");
        let _ = client.receiver.recv();
        let done = Notification::new("initialized".into(), serde_json::json!({}));
        client
            .sender
            .send(Message::Notification(done))
            .expect("the server runs");
        let uri: lt::Uri = "file:///bench.task".parse().expect("a valid URI");
        let open = lt::DidOpenTextDocumentParams {
            text_document: lt::TextDocumentItem::new(
                uri.clone(),
                "taskframe".into(),
                1,
                text.into(),
            ),
        };
        let s = BenchSession {
            client,
            server: Some(handle),
            version: 1,
            uri,
        };
        s.send("textDocument/didOpen", open);
        s.wait_published();
        s
    }

    fn send(&self, method: &str, params: impl serde::Serialize) {
        let n = Notification::new(method.into(), params);
        self.client
            .sender
            .send(Message::Notification(n))
            .expect("the server runs");
    }

    fn wait_published(&self) {
        while let Ok(m) = self.client.receiver.recv() {
            if let Message::Notification(n) = m
                && n.method == "textDocument/publishDiagnostics"
            {
                return;
            }
        }
    }

    /// Send the whole new text as a change; the time until its diagnostics
    /// arrive (including the debounce).
    pub fn change(&mut self, text: &str) -> Duration {
        self.version += 1;
        let p = lt::DidChangeTextDocumentParams {
            text_document: lt::VersionedTextDocumentIdentifier::new(self.uri.clone(), self.version),
            content_changes: vec![lt::TextDocumentContentChangeEvent {
                range: None,
                range_length: None,
                text: text.into(),
            }],
        };
        let start = Instant::now();
        self.send("textDocument/didChange", p);
        self.wait_published();
        start.elapsed()
    }
}

impl Drop for BenchSession {
    fn drop(&mut self) {
        let req = Request::new(2.into(), "shutdown".into(), serde_json::Value::Null);
        let _ = self.client.sender.send(Message::Request(req));
        let _ = self.client.receiver.recv();
        self.send("exit", serde_json::Value::Null);
        if let Some(h) = self.server.take() {
            let _ = h.join();
        }
    }
}
