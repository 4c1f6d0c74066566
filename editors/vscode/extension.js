// Starts `taskframe lsp` for .task files. The server does the work:
// diagnostics, hover, completion, go to definition, references, rename,
// quick fixes and semantic highlighting.
const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const command = vscode.workspace.getConfiguration("taskframe").get("server.path") || "taskframe";
  client = new LanguageClient(
    "taskframe",
    "taskframe",
    { command, args: ["lsp"] },
    { documentSelector: [{ scheme: "file", language: "taskframe" }] },
  );
  context.subscriptions.push(client);
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
