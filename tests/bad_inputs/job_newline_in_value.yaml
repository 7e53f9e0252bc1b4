segment:
  layering: "spi\nral"
