<?xml version="1.0"?>
<!-- Thrust equals the engine's output: no propeller model, no lag (FGThruster with type "direct"). -->
<direct name="osprey_direct">
</direct>
