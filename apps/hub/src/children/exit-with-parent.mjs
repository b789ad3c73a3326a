// Preloaded (node --import) into the hub's supervised children: a child ends when its parent does,
// even when the parent was killed without a chance to stop it. The IPC channel closes then.
if (process.send) {
  process.on('disconnect', () => process.exit(0));
}
