import react from '@vitejs/plugin-react';
import { defineConfig } from 'vite';

// The build goes into the Python package (git-ignored), which `sidewalk serve` serves at /
// and a wheel carries. `npm run dev` proxies the API to a `sidewalk serve` on :8000.
export default defineConfig({
  plugins: [react()],
  build: {
    outDir: '../server/web_dist',
    emptyOutDir: true,
    chunkSizeWarningLimit: 1024,
  },
  server: {
    proxy: { '/api': 'http://127.0.0.1:8000', '/healthz': 'http://127.0.0.1:8000' },
  },
});
