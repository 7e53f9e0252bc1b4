segment:
  h_mm: 80
---
segment:
  h_mm: 5
