import { defineConfig } from 'vite';

// `uvbrush serve` serves the built files; `npm run dev` proxies the API to a running server.
export default defineConfig({
  base: './',
  build: { target: 'es2022', chunkSizeWarningLimit: 1200, sourcemap: true },
  server: { proxy: { '/api': 'http://127.0.0.1:8080' } },
});
