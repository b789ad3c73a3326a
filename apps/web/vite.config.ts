import { defineConfig } from 'vite';

// The hub serves the built app at `/`; in development Vite serves it and forwards the hub's
// endpoints to a hub on HUB_URL (default port 8080), WebSockets included.
const hub = process.env.HUB_URL ?? 'http://localhost:8080';

export default defineConfig({
  build: { outDir: 'dist', emptyOutDir: true, target: 'es2022', chunkSizeWarningLimit: 1500 },
  worker: { format: 'es' },
  server: {
    proxy: {
      '/hub': { target: hub, ws: true, changeOrigin: true },
      '/healthz': { target: hub, changeOrigin: true },
      '/metrics': { target: hub, changeOrigin: true },
    },
  },
});
