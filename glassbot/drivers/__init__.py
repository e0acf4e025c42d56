"""Device drivers: sans-IO codecs (cola_a, arcos) and thin asyncio clients (sick_lms100, aria_p3dx)."""
