THING = {"made": "lazily"}
