// Which way imports may go (CONTRIBUTING.md draws the picture). Checked by `node scripts/check-deps.mjs`,
// which `npm test` runs; the script also refuses a cycle between any two folders (parent and child
// included), which dependency-cruiser's own folder scope does not see.
//
//   protocol <- client, protocol <- sim, (client, sim) <- services, apps on top; e2e, bench and
//   examples above everything; @cam/testing stands alone and only tests import it. Inside the hub: signalr <- metrics <- cam <- cam/handover, and the
//   files at the top of apps/hub/src (server, main, index) over all of them.

/** Imports that resolve to another workspace through a relative path instead of its package name. */
const WORKSPACE = '^(packages|apps)/([^/]+)/';
const ABOVE_PACKAGES = '^(apps|e2e|bench|examples)/';

/** @type {import('dependency-cruiser').IConfiguration} */
module.exports = {
  forbidden: [
    {
      name: 'no-circular',
      severity: 'error',
      comment: 'Modules import each other in a circle: move what both need into a module below them.',
      from: {},
      to: { circular: true },
    },
    {
      name: 'no-circular-folders',
      severity: 'error',
      scope: 'folder',
      comment: 'Two folders depend on each other: one of them must be below the other.',
      from: {},
      to: { circular: true },
    },
    {
      name: 'workspace-by-package-name',
      severity: 'error',
      comment: "Reach another workspace through its package name and its package.json 'exports', never by a relative path into its files.",
      from: { path: WORKSPACE },
      to: { path: '^(packages|apps)/', pathNot: '^$1/$2/', dependencyTypes: ['local'] },
    },
    {
      name: 'protocol-stands-alone',
      severity: 'error',
      comment: '@cam/protocol is the bottom: it depends on no other workspace.',
      from: { path: '^packages/protocol/' },
      to: { path: '^(packages/(client|sim|services)|apps|e2e|bench|examples)/' },
    },
    {
      name: 'client-on-protocol',
      severity: 'error',
      comment: '@cam/client depends on @cam/protocol only.',
      from: { path: '^packages/client/' },
      to: { path: '^(packages/(sim|services)|apps|e2e|bench|examples)/' },
    },
    {
      name: 'sim-on-protocol',
      severity: 'error',
      comment: '@cam/sim is pure: it depends on @cam/protocol only (no network, so not on the client).',
      from: { path: '^packages/sim/' },
      to: { path: '^(packages/(client|services)|apps|e2e|bench|examples)/' },
    },
    {
      name: 'testing-stands-alone',
      severity: 'error',
      comment: '@cam/testing (the shared test utilities) depends on no other workspace, so every test can use it.',
      from: { path: '^packages/testing/' },
      to: { path: '^(packages/(?!testing/)|apps/|e2e/|bench/|examples/)' },
    },
    {
      name: 'testing-only-in-tests',
      severity: 'error',
      comment: 'Only tests (and e2e, bench) import @cam/testing; the code that ships does not.',
      from: { path: '^(packages|apps)/[^/]+/(src|bin)/', pathNot: '^packages/testing/' },
      to: { path: '^packages/testing/' },
    },
    {
      name: 'packages-below-apps',
      severity: 'error',
      comment: 'Packages (tests included) never depend on an app, e2e, bench or examples: tests that need the hub live in apps/hub/test.',
      from: { path: '^packages/' },
      to: { path: ABOVE_PACKAGES },
    },
    {
      name: 'apps-apart',
      severity: 'error',
      comment: 'The hub and the web app do not import each other; what they share is in a package.',
      from: { path: '^apps/(hub|web)/' },
      to: { path: '^apps/', pathNot: '^apps/$1/' },
    },
    {
      name: 'apps-below-tools',
      severity: 'error',
      comment: 'Apps never depend on e2e, bench or examples.',
      from: { path: '^apps/' },
      to: { path: '^(e2e|bench|examples)/' },
    },
    {
      name: 'hub-signalr-knows-no-cam',
      severity: 'error',
      comment: 'apps/hub/src/signalr is a generic SignalR server: it knows nothing of the CAM hub, metrics or the files above it.',
      from: { path: '^apps/hub/src/signalr/' },
      to: { path: '^apps/hub/src/', pathNot: '^apps/hub/src/signalr/' },
    },
    {
      name: 'hub-metrics-below-cam',
      severity: 'error',
      comment: 'apps/hub/src/metrics sits on signalr only; the CAM hub counts through it.',
      from: { path: '^apps/hub/src/metrics/' },
      to: { path: '^apps/hub/src/', pathNot: '^apps/hub/src/(metrics|signalr)/' },
    },
    {
      name: 'hub-handover-on-cam',
      severity: 'error',
      comment: 'The worker hand-over plugs into the CAM hub; the CAM hub does not know it.',
      from: { path: '^apps/hub/src/cam/', pathNot: '^apps/hub/src/cam/handover/' },
      to: { path: '^apps/hub/src/cam/handover/' },
    },
    {
      name: 'hub-top-files-on-top',
      severity: 'error',
      comment: 'The files at the top of apps/hub/src (server, main, index) compose the folders below; no folder imports them.',
      from: { path: '^apps/hub/src/[^/]+/' },
      to: { path: '^apps/hub/src/[^/]+$' },
    },
  ],
  options: {
    doNotFollow: { path: 'node_modules' },
    exclude: { path: '(^|/)(node_modules|dist)/' },
    // Type-only imports are dependencies too.
    tsPreCompilationDeps: true,
    tsConfig: { fileName: 'tsconfig.json' },
    combinedDependencies: false,
    // Workspaces resolve through their package.json 'exports', as Node and the bundler resolve them.
    enhancedResolveOptions: {
      exportsFields: ['exports'],
      conditionNames: ['import', 'require', 'node', 'default'],
      mainFields: ['module', 'main', 'types'],
      extensions: ['.ts', '.mts', '.js', '.mjs', '.cjs', '.json'],
    },
  },
};
