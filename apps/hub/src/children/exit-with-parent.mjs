// Preloaded (node --import) into the hub's supervised children: a child ends when its parent does,
// even when the parent was killed without a chance to stop it. The IPC channel closes then.
// The channel itself must not keep the child alive: a child whose work is done (a scenario run that
// finished or failed) exits as it would without a parent.
if (process.send) {
  process.on('disconnect', () => process.exit(0));
  // A parent gone before this ran: the channel may have closed already, with no one listening.
  if (!process.connected) process.exit(0);
  process.channel?.unref();
}
