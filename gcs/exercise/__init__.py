"""``sar-gcs exercise``: whole incidents simulated through the real daemon and flying mock vehicles."""
